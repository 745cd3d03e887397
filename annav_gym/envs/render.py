"""pygame drawing of a :class:`~annav_gym.envs.tracking.TrackingEnv` (imported lazily)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_SIZE_PX = 600
_BG, _PATH, _TRAIL, _ROBOT, _REF = (
    (250, 250, 250),
    (150, 150, 220),
    (220, 120, 60),
    (40, 40, 40),
    (30, 160, 60),
)


class Renderer:
    """Draw the reference path, the trail, the robot footprint and heading, the reference point.

    The view is centred on the reference path (first 60 s) with a margin; 1 px = scale m.
    """

    def __init__(self, mode: str, fps: int) -> None:
        try:
            import pygame
        except ImportError as exc:  # pragma: no cover - pygame is a dependency
            raise ImportError("rendering needs pygame: pip install pygame") from exc
        self.pygame = pygame
        self.mode, self.fps = mode, fps
        if mode == "human":
            pygame.display.init()
            self.screen = pygame.display.set_mode((_SIZE_PX, _SIZE_PX))
            self.clock = pygame.time.Clock()
        self.surface = pygame.Surface((_SIZE_PX, _SIZE_PX))
        self._frame_key: Any = None

    def _frame(self, env: Any) -> None:
        n = int(60.0 / env.control_dt)
        pts = env.task.references[0].rows(0, n)[:, :2]
        lo, hi = pts.min(axis=0) - 0.8, pts.max(axis=0) + 0.8
        self.scale = (_SIZE_PX - 20) / float(max(hi - lo))
        self.centre = 0.5 * (lo + hi)
        self.path_px = [self._px(p) for p in pts[:: max(1, len(pts) // 400)]]

    def _px(self, p: np.ndarray) -> tuple[int, int]:
        x = (p[0] - self.centre[0]) * self.scale + _SIZE_PX / 2
        y = _SIZE_PX / 2 - (p[1] - self.centre[1]) * self.scale
        return int(x), int(y)

    def draw(self, env: Any) -> np.ndarray | None:
        """Render one frame; returns an (H, W, 3) uint8 array in ``rgb_array`` mode."""
        pg = self.pygame
        key = id(env.task.references[0])
        if key != self._frame_key:
            self._frame(env)
            self._frame_key = key
        surf = self.surface
        surf.fill(_BG)
        if len(self.path_px) > 1:
            pg.draw.lines(surf, _PATH, False, self.path_px, 2)
        for wall in env.world.walls:
            pg.draw.line(surf, _ROBOT, self._px(wall.a), self._px(wall.b), 3)
        if len(env.trail) > 1:
            pg.draw.lines(surf, _TRAIL, False, [self._px(p) for p in env.trail], 2)
        x, y, th = env.kin[0, :3]
        c = env.world.params[0].chassis
        cs, sn = math.cos(th), math.sin(th)
        hl, hw, off = 0.5 * c.length_m, 0.5 * c.width_m, c.footprint_offset_m
        corners = [(off - hl, -hw), (off + hl, -hw), (off + hl, hw), (off - hl, hw)]
        poly = [self._px(np.array([x + cs * a - sn * b, y + sn * a + cs * b])) for a, b in corners]
        pg.draw.polygon(surf, _ROBOT, poly, 2)
        pg.draw.line(
            surf,
            _ROBOT,
            self._px(np.array([x, y])),
            self._px(np.array([x + cs * hl, y + sn * hl])),
            3,
        )
        ref = env.task.window.current(0)
        pg.draw.circle(surf, _REF, self._px(ref[:2]), 5)
        if self.mode == "human":
            self.screen.blit(surf, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self.clock.tick(self.fps)
            return None
        return np.transpose(np.array(pg.surfarray.pixels3d(surf)), (1, 0, 2)).copy()

    def close(self) -> None:
        """Close the window."""
        if self.mode == "human":
            self.pygame.display.quit()
