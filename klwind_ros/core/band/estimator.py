"""A band estimator from the joints alone: the wraps counted from the right arm's motion and
a band polygon placed from the forward kinematics, for GLI feedback where nothing measures
the band (a real Baxter; the paper computed its GLI from a polygon placed the same way).

The count rule (:class:`WrapCounter`) recognises the plunge, the one motion that winds the
physics band (:mod:`klwind_ros.teach.plunge`):

1. a *pointing* begins when the object's axis comes within ``point_deg`` of the line from its
   hook point to the tool's peg (the fork's middle);
2. while pointing, the object's roll about its own axis is accumulated (unwrapped, measured
   against the peg axis projected across the object), and its largest excursion kept;
3. the pointing ends when the axis is more than ``level_deg`` from that line; it adds a wrap
   if the largest excursion reached ``roll_deg``.

A spin of the object held level (the valve between two plunges) is no pointing, so it adds
nothing, and a pointing without the roll (an approach, an aborted plunge) adds nothing.

The polygon (:class:`BandEstimator`) is the band the physics world starts with for that
count at the poses now (:func:`~klwind_ros.core.band.physics.starting_band`): half a turn and
``wraps`` turns round the object at its hook point, then round the tool's pegs. Its GLI with
the object's polyline is the estimate.

What it cannot see, said plainly: a band that slips, is pulled off (a
:class:`~klwind_ros.core.band.physics.BandTug`) or unwinds without an arm motion that tells;
and the band's shape *during* a plunge, while the object points at the fork and rolls. There
the estimate is the count's starting band in the pointing geometry, about 0.4 below the
level it held before the plunge, while the physics band's GLI rises gradually toward the
next level. Measured on the shipped physics demonstrations (``docs/estimator.md``,
``bench/estimator_accuracy.py``): the count right in 10 of 10 and the GLI within 0.05 over
each last second, within 0.15 in about half the samples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .gli import gli
from .physics import PhysicsSettings, starting_band, tool_peg
from .scene import SceneGeometry, rod_axis, rod_polyline


@dataclass(frozen=True)
class CounterSettings:
    """The count rule's thresholds (see the module docstring), deg. The defaults are the
    plunge's signature on the shipped physics set: its pointings roll 178 to 200 deg at their
    largest and 107 to 127 deg net; a level object is about 88 deg from the line."""

    point_deg: float = 30.0
    level_deg: float = 60.0
    roll_deg: float = 150.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise ValueError(f'{f.name}: a finite number > 0, got {value!r}')
        if self.point_deg >= self.level_deg or self.level_deg >= 180:
            raise ValueError(f'point_deg {self.point_deg} must be below level_deg '
                             f'{self.level_deg}, and that below 180')


class WrapCounter:
    """The count rule of the module docstring, fed one pair of gripper poses at a time.

    Parameters
    ----------
    geom : the scene geometry (object and hook point).
    physics : the physics settings that describe the tool (peg offset and axis).
    settings : the rule's thresholds.
    wraps : the count to start from (0: hooked).

    Attributes
    ----------
    wraps : wraps counted so far.
    pointing : whether a pointing is under way.
    roll_rad : the roll accumulated in this pointing (0 outside one), rad.
    angle_deg : the object's axis from its line to the tool at the last update, deg.
    """

    def __init__(self, geom: SceneGeometry, physics: PhysicsSettings,
                 settings: CounterSettings = CounterSettings(), wraps: int = 0) -> None:
        self.geom, self.physics, self.settings = geom, physics, settings
        self.reset(wraps)

    def reset(self, wraps: int = 0) -> None:
        """Start again from ``wraps`` wraps, with no pointing under way."""
        if isinstance(wraps, bool) or not isinstance(wraps, (int, np.integer)) or wraps < 0:
            raise ValueError(f'wraps: an integer >= 0, got {wraps!r}')
        self.wraps = int(wraps)
        self.pointing = False
        self.roll_rad = self._peak = self._prev = 0.0
        self.angle_deg = float('nan')

    def update(self, right_pose: np.ndarray, left_pose: np.ndarray) -> int:
        """Take the gripper poses (4, 4) now; return the wraps counted."""
        g = self.geom
        base, u = rod_axis(right_pose, g)
        peg, peg_axis = tool_peg(left_pose, self.physics.peg_offset_m, self.physics.peg_axis)
        to_tool = peg - (base + g.hook_position_m * u)
        cos = u @ to_tool / max(float(np.linalg.norm(to_tool)), 1e-12)
        self.angle_deg = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
        # the roll: the gripper's x axis against the peg axis, both across the object
        ref = peg_axis - (peg_axis @ u) * u
        x = right_pose[:3, 0] - (right_pose[:3, 0] @ u) * u
        roll = float(np.arctan2(np.cross(ref, x) @ u, ref @ x))
        s = self.settings
        if not self.pointing:
            if self.angle_deg < s.point_deg:
                self.pointing, self.roll_rad, self._peak, self._prev = True, 0.0, 0.0, roll
            return self.wraps
        self.roll_rad += (roll - self._prev + np.pi) % (2 * np.pi) - np.pi
        self._prev = roll
        if abs(self.roll_rad) > abs(self._peak):
            self._peak = self.roll_rad
        if self.angle_deg > s.level_deg:
            self.wraps += int(abs(self._peak) >= np.radians(s.roll_deg))
            self.pointing, self.roll_rad = False, 0.0
        return self.wraps


@dataclass(frozen=True)
class BandEstimate:
    """What the estimator says at one pair of poses.

    band : (n, 3) the placed band polygon (closed), base frame, m.
    object : (m, 3) the object's polyline, base frame, m.
    gli : the GLI of band and object.
    wraps : the wraps counted.
    pointing : whether a plunge's pointing is under way (the polygon is least right then).
    """

    band: np.ndarray = field(repr=False)
    object: np.ndarray = field(repr=False)
    gli: float
    wraps: int
    pointing: bool


class BandEstimator:
    """Counts wraps from the arm's motion and places the band for that count.

    Parameters
    ----------
    geom : the scene geometry.
    physics : the physics settings that describe the tool and the band (peg offset, axis and
        radius, the fork's width, the band's radius, the pitch between turns).
    counter : the count rule's thresholds.
    wraps : the count to start from (0: hooked; the world's ``wound1`` is 1).
    vertices : vertices of the published polygon (the planner refuses more than 500; the
        GLI of 120 is within 0.008 of 400's on the shipped demonstrations).
    quantum_m : the polygon's vertices and the object's on a grid of this size, m (0: none);
        a message's float32 coordinates hold a fine enough grid exactly, so the GLI it gives
        is a consumer's of the polygon.
    """

    def __init__(self, geom: SceneGeometry, physics: PhysicsSettings,
                 counter: CounterSettings = CounterSettings(), wraps: int = 0,
                 vertices: int = 120, quantum_m: float = 0.0) -> None:
        if isinstance(vertices, bool) or not isinstance(vertices, (int, np.integer)) \
                or vertices < 8:
            raise ValueError(f'vertices: an integer >= 8, got {vertices!r}')
        if not (isinstance(quantum_m, (int, float)) and math.isfinite(quantum_m)
                and 0 <= quantum_m < 0.01):
            raise ValueError(f'quantum_m: a number in [0, 0.01), got {quantum_m!r}')
        self.geom, self.physics, self.vertices = geom, physics, int(vertices)
        self.quantum_m = float(quantum_m)
        self.counter = WrapCounter(geom, physics, counter, wraps)

    @property
    def wraps(self) -> int:
        return self.counter.wraps

    def reset(self, wraps: int = 0) -> None:
        """Start counting again from ``wraps`` (a band put back on by hand, a new trial)."""
        self.counter.reset(wraps)

    def place(self, right_pose: np.ndarray, left_pose: np.ndarray) -> BandEstimate:
        """The band for the count as it stands, at these poses (the count not advanced)."""
        band, _ = starting_band(self.geom, self.physics, right_pose, left_pose,
                                self.counter.wraps, samples=self.vertices)
        rod = rod_polyline(right_pose, self.geom)
        if self.quantum_m:
            band, rod = (np.round(p / self.quantum_m) * self.quantum_m for p in (band, rod))
        return BandEstimate(band, rod, float(gli(band, rod, closed_a=True)),
                            self.counter.wraps, self.counter.pointing)

    def update(self, right_pose: np.ndarray, left_pose: np.ndarray) -> BandEstimate:
        """Take the gripper poses (4, 4) now: advance the count, place the band."""
        for name, pose in (('right_pose', right_pose), ('left_pose', left_pose)):
            if np.shape(pose) != (4, 4) or not np.all(np.isfinite(pose)):
                raise ValueError(f'{name}: a finite (4, 4) pose, got shape {np.shape(pose)}')
        self.counter.update(right_pose, left_pose)
        return self.place(right_pose, left_pose)
