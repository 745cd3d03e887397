"""Physics of the differential-drive robot: batched dynamics core and the pymunk world."""

from annav_gym.physics.world import DiffDriveWorld, Wall, validate_substeps

__all__ = ["DiffDriveWorld", "Wall", "validate_substeps"]
