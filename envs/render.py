"""Top-view drawing of a field with pygame-ce: off-screen surfaces unless a window is asked for."""

from __future__ import annotations

import math
import os

import numpy as np

from envs.field import FieldSpec

MAGENTA, CYAN = (230, 0, 200), (0, 200, 230)
BLUE, YELLOW = (40, 80, 255), (250, 220, 0)
BALL, GREY = (255, 140, 0), (160, 160, 160)
CARPET, LINE = (20, 120, 40), (240, 240, 240)


class FieldRenderer:
    """Draws robots and ball on an MSL field; `frame()` returns uint8 H×W×3."""

    def __init__(self, field: FieldSpec, scale: float = 40.0, human: bool = False):
        if not human:
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # off-screen: no window, no display needed
        import pygame

        self._pg = pygame
        self.field = field
        self.scale = scale
        self.human = human
        w = int((field.length + 2 * field.margin) * scale)
        h = int((field.width + 2 * field.margin) * scale)
        pygame.display.init() if human else None
        self.surface = pygame.display.set_mode((w, h)) if human else pygame.Surface((w, h))
        self._background = self._draw_field(pygame.Surface((w, h)))
        self._font = None

    def _px(self, x: float, y: float) -> tuple[int, int]:
        f, s = self.field, self.scale
        return int((x + f.half_length + f.margin) * s), int((f.half_width + f.margin - y) * s)

    def _draw_field(self, surf):
        pg, f, s = self._pg, self.field, self.scale
        surf.fill(CARPET)
        hx, hy = f.half_length, f.half_width
        pg.draw.rect(surf, LINE, pg.Rect(*self._px(-hx, hy), int(f.length * s), int(f.width * s)), 2)
        pg.draw.line(surf, LINE, self._px(0, hy), self._px(0, -hy), 2)
        pg.draw.circle(surf, LINE, self._px(0, 0), int(f.centre_radius * s), 2)
        for side, colour in ((1, BLUE), (-1, YELLOW)):
            for depth, width in ((f.penalty_depth, f.penalty_width), (f.goal_area_depth, f.goal_area_width)):
                x0 = side * hx if side < 0 else hx - depth
                pg.draw.rect(surf, LINE, pg.Rect(*self._px(x0, width / 2), int(depth * s), int(width * s)), 2)
            gx = hx if side > 0 else -hx - f.goal_depth
            pg.draw.rect(surf, colour, pg.Rect(*self._px(gx, f.goal_width / 2), int(f.goal_depth * s),
                                               int(f.goal_width * s)))
        return surf

    def frame(self, robots: list[tuple[float, float, float, tuple]], ball: tuple[float, float],
              robot_radius: float, ball_radius: float, caption: str | None = None) -> np.ndarray:
        """Draw robots (x, y, heading, colour) and the ball; returns the picture as uint8 H×W×3."""
        pg, s = self._pg, self.scale
        surf = self.surface
        surf.blit(self._background, (0, 0))
        for x, y, th, colour in robots:
            c = self._px(x, y)
            pg.draw.circle(surf, colour, c, max(2, int(robot_radius * s)))
            tip = self._px(x + robot_radius * math.cos(th), y + robot_radius * math.sin(th))
            pg.draw.line(surf, (0, 0, 0), c, tip, 3)
        pg.draw.circle(surf, BALL, self._px(*ball), max(2, int(ball_radius * s)))
        if caption:
            if self._font is None:  # once: a new Font loads the file and has no glyphs cached
                pg.font.init()
                self._font = pg.font.Font(None, 24)
            surf.blit(self._font.render(caption, True, LINE), (8, 6))
        if self.human:
            pg.event.pump()
            pg.display.flip()
        # pygame's row-major bytes: surfarray's copy is column-major, and made row-major it was a second, slow copy
        rgb = np.frombuffer(pg.image.tobytes(surf, "RGB"), np.uint8).reshape(surf.get_height(), surf.get_width(), 3)
        return rgb.copy()  # writable, as before

    def close(self) -> None:
        if self.human:
            self._pg.display.quit()
