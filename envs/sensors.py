"""Simulated cameras of an MSL robot, egocentric, as the paper's robot sees the field.

Normal (forward) camera: a pinhole camera `height` m above the floor, pitched down by `pitch`, with
horizontal / vertical fields of view `hfov` / `vfov`. A ground point is seen at normalised image
coordinates (u, v) in [-1, 1]: u is +1 at the left image edge, v is +1 at the top (far) and -1 at the
bottom (near). Points outside the image or farther than `max_range` are invisible and read (0, 0, 0).

Omni-directional camera: a hyperbolic mirror sees all around; it gives the bearing (radians,
counter-clockwise from the robot's heading, in (-pi, pi]) and the distance of each object up to
`max_range`. Distance noise grows with distance, as with a real mirror's radial resolution.

Both read the world state only through plain arrays (positions, headings), so other code (e.g. a
learner reconstructing a teammate's view) can call them on reconstructed poses.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np


def wrap_angle(a: float) -> float:
    """Wrap an angle into (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


@dataclass(frozen=True)
class NormalCamera:
    height: float = 0.6
    pitch: float = math.radians(30.0)
    hfov: float = math.radians(70.0)
    vfov: float = math.radians(50.0)
    max_range: float = 8.0

    def project(self, px: float, py: float, heading: float, tx: float, ty: float) -> tuple[float, float, float]:
        """(visible, u, v) of ground point (tx, ty) seen from a robot at (px, py) facing `heading`."""
        dx, dy = tx - px, ty - py
        c, s = math.cos(heading), math.sin(heading)
        fwd, left = c * dx + s * dy, -s * dx + c * dy
        if fwd <= 1e-3 or math.hypot(fwd, left) > self.max_range:
            return 0.0, 0.0, 0.0
        u = math.atan2(left, fwd) / (self.hfov / 2.0)
        # Elevation of the ray relative to the optical axis: v = +1 at the top edge of the image.
        v = (self.pitch - math.atan2(self.height, fwd)) / (self.vfov / 2.0)
        if abs(u) > 1.0 or abs(v) > 1.0:
            return 0.0, 0.0, 0.0
        return 1.0, u, v


@dataclass(frozen=True)
class OmniCamera:
    max_range: float = 12.0

    def measure(self, px: float, py: float, heading: float, tx: float, ty: float) -> tuple[float, float]:
        """(bearing, distance) of (tx, ty); distance is clipped to `max_range`."""
        dx, dy = tx - px, ty - py
        return wrap_angle(math.atan2(dy, dx) - heading), min(math.hypot(dx, dy), self.max_range)


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian sensor noise; all zeros gives noise-free sensors."""

    image: float = 0.0  # std of u and v on the normal image
    bearing: float = 0.0  # std of omni bearings, rad
    distance: float = 0.0  # relative std of omni distances (0.05 = 5 % of the distance)

    @property
    def enabled(self) -> bool:
        return self.image > 0.0 or self.bearing > 0.0 or self.distance > 0.0


class Sensors:
    """Both cameras plus noise; `normal` and `omni` append features to a list for speed."""

    def __init__(self, normal: NormalCamera | None = None, omni: OmniCamera | None = None,
                 noise: SensorNoise | None = None):
        self.normal_camera = normal or NormalCamera()
        self.omni_camera = omni or OmniCamera()
        self.noise = noise or SensorNoise()

    def normal(self, out: list, pose, target, rng: np.random.Generator | None) -> None:
        vis, u, v = self.normal_camera.project(pose[0], pose[1], pose[2], target[0], target[1])
        if vis and rng is not None and self.noise.image > 0.0:
            u += float(rng.normal(0.0, self.noise.image))
            v += float(rng.normal(0.0, self.noise.image))
        out += (vis, u, v)

    def omni(self, out: list, pose, target, rng: np.random.Generator | None) -> None:
        b, d = self.omni_camera.measure(pose[0], pose[1], pose[2], target[0], target[1])
        if rng is not None and self.noise.enabled:
            b = wrap_angle(b + float(rng.normal(0.0, self.noise.bearing)))
            d = max(0.0, d * (1.0 + float(rng.normal(0.0, self.noise.distance))))
        out += (b, d)
