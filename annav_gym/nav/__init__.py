"""Navigation among obstacles: maps, occupancy grids and the navigation environments."""
