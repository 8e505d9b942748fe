"""Geometry of a RoboCup Middle Size League field.

Coordinates are metres in a right-handed frame with the origin at the centre spot, +x towards the
*blue* goal, +y to the left when looking along +x. Angles are radians, counter-clockwise from +x.
The carpet extends `margin` metres beyond the lines; robots and the ball are kept on it by walls.
"""

from __future__ import annotations

from dataclasses import dataclass
import math


@dataclass(frozen=True)
class FieldSpec:
    """Dimensions of the field (MSL rules, scaled to the paper's simulator)."""

    length: float = 18.0  # touch-line length (x extent between goal lines)
    width: float = 12.0  # goal-line length (y extent between touch lines)
    goal_width: float = 2.0  # inner distance between the posts
    goal_depth: float = 0.6
    penalty_depth: float = 2.25  # penalty area: depth from the goal line ...
    penalty_width: float = 6.5  # ... and its extent along the goal line
    goal_area_depth: float = 0.75
    goal_area_width: float = 3.5
    centre_radius: float = 2.0
    margin: float = 1.0  # carpet beyond the lines

    @property
    def half_length(self) -> float:
        return self.length / 2.0

    @property
    def half_width(self) -> float:
        return self.width / 2.0

    def in_goal(self, x: float, y: float) -> int:
        """+1 if a point is inside the blue goal, -1 inside the yellow goal, 0 otherwise."""
        if abs(y) < self.goal_width / 2.0 and self.half_length < abs(x) <= self.half_length + self.goal_depth:
            return 1 if x > 0 else -1
        return 0

    def in_penalty_area(self, x: float, y: float, side: int, pad: float = 0.0) -> bool:
        """True if (x, y) lies inside the penalty area in front of goal `side`, grown by `pad`."""
        depth_from_line = self.half_length - side * x
        return -pad <= depth_from_line <= self.penalty_depth + pad and abs(y) <= self.penalty_width / 2.0 + pad

    def push_out_of_penalty_area(self, x: float, y: float, side: int, pad: float) -> tuple[float, float]:
        """Nearest point to (x, y) outside the padded penalty area of goal `side` (identity if already out)."""
        if not self.in_penalty_area(x, y, side, pad):
            return x, y
        front_x = side * (self.half_length - self.penalty_depth - pad)
        edge_y = math.copysign(self.penalty_width / 2.0 + pad, y if y != 0.0 else 1.0)
        # Leave through the front line or the nearer side line, whichever is closer.
        if abs(x - front_x) <= abs(y - edge_y):
            return front_x, y
        return x, edge_y
