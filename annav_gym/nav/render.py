"""pygame drawing of a navigation robot and its map (imported lazily by the envs).

One frame shows the arena and its obstacles, the goal disc, the beams of the range sensor
(to where each one reads), the trail, the path overlay an agent set, and the footprint
with its heading.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from annav_gym.envs.render import PygameWindow
from annav_gym.nav.shapes import Box, Circle

_SIZE_PX = 600
_BG, _OBST, _WALL, _GOAL = (250, 250, 250), (90, 90, 90), (40, 40, 40), (30, 160, 60)
_BEAM, _HIT, _TRAIL, _PATH = (240, 170, 170), (200, 40, 40), (220, 120, 60), (60, 90, 220)
_MOVING, _ROBOT = (150, 90, 170), (20, 20, 20)


class NavRenderer(PygameWindow):
    """Draw robot ``i`` of a :class:`~annav_gym.nav.core.NavCore` on its map.

    Args:
        mode: ``"human"`` or ``"rgb_array"``.
        fps: Frame rate of the ``human`` window.
    """

    def __init__(self, mode: str, fps: int) -> None:
        try:
            import pygame
        except ImportError as exc:  # pragma: no cover - pygame is a dependency
            raise ImportError("rendering needs pygame: pip install pygame") from exc
        self.pygame, self.mode, self.fps = pygame, mode, fps
        if mode == "human":
            pygame.display.init()
            self.screen = pygame.display.set_mode((_SIZE_PX, _SIZE_PX))
            self.clock = pygame.time.Clock()
        self.surface = pygame.Surface((_SIZE_PX, _SIZE_PX))
        self.scale, self.centre = 1.0, np.zeros(2)

    def _px(self, x: float, y: float) -> tuple[int, int]:
        return (int((x - self.centre[0]) * self.scale + _SIZE_PX / 2),
                int(_SIZE_PX / 2 - (y - self.centre[1]) * self.scale))  # fmt: skip

    def draw(
        self,
        core: Any,
        i: int,
        trail: Iterable[tuple[float, float]],
        path: np.ndarray | None,
    ) -> np.ndarray | None:
        """Render one frame; returns an (H, W, 3) uint8 array in ``rgb_array`` mode."""
        pg, surf = self.pygame, self.surface
        nav_map = core.scene.maps[i]
        x0, y0, x1, y1 = nav_map.bounds_m
        self.scale = (_SIZE_PX - 20) / max(x1 - x0, y1 - y0)
        self.centre = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1)])
        surf.fill(_BG)
        corners = [self._px(x0, y0), self._px(x1, y0), self._px(x1, y1), self._px(x0, y1)]
        pg.draw.polygon(surf, _WALL, corners, 3)
        gx, gy = nav_map.goal
        pg.draw.circle(
            surf, _GOAL, self._px(gx, gy), max(2, int(nav_map.goal_radius_m * self.scale))
        )
        for o in nav_map.obstacles:
            if isinstance(o, Circle):
                pg.draw.circle(
                    surf, _OBST, self._px(o.x_m, o.y_m), max(1, int(o.radius_m * self.scale))
                )
            elif isinstance(o, Box):
                pg.draw.polygon(surf, _OBST, [self._px(*p) for p in o.corners()])
            else:
                width = max(2, int(2 * o.radius_m * self.scale))
                pg.draw.line(surf, _OBST, self._px(o.ax_m, o.ay_m), self._px(o.bx_m, o.by_m), width)
        first = int(core.scene.n_static_circles[i])
        for cx, cy, r in core.scene.circles[i, first : int(core.scene.n_circles[i])]:
            pg.draw.circle(surf, _MOVING, self._px(cx, cy), max(1, int(r * self.scale)))
        x, y, th = core.kin[i, :3]
        task = core.task
        ox, oy = x + math.cos(th) * task.sensor.offset_m, y + math.sin(th) * task.sensor.offset_m
        ranges = task.ranges_true[i]
        for angle, dist in zip(task.beam_angles, ranges, strict=True):
            end = self._px(ox + dist * math.cos(th + angle), oy + dist * math.sin(th + angle))
            pg.draw.line(surf, _BEAM, self._px(ox, oy), end, 1)
            if dist < task.sensor.range_m:
                pg.draw.circle(surf, _HIT, end, 2)
        if path is not None and len(path) > 1:
            pg.draw.lines(surf, _PATH, False, [self._px(*p) for p in path], 2)
        points = [self._px(*p) for p in trail]
        if len(points) > 1:
            pg.draw.lines(surf, _TRAIL, False, points, 2)
        c = core.world.params[i].chassis
        cs, sn = math.cos(th), math.sin(th)
        hl, hw, off = 0.5 * c.length_m, 0.5 * c.width_m, c.footprint_offset_m
        foot = [(off - hl, -hw), (off + hl, -hw), (off + hl, hw), (off - hl, hw)]
        pg.draw.polygon(surf, _ROBOT, [self._px(x + cs * a - sn * b, y + sn * a + cs * b)
                                       for a, b in foot], 2)  # fmt: skip
        pg.draw.line(
            surf, _ROBOT, self._px(x, y), self._px(x + cs * (off + hl), y + sn * (off + hl)), 3
        )
        return self._present(surf)
