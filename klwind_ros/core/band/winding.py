"""The winding world: a kinematic stand-in for the rubber band (design notes, section 5).

It follows the paper's own assumption: the band is taut and follows its contact polygon. It is
not band physics. Its state is the winding progress ``phi`` (turns, continuous).

``phi`` is the accumulated, unwrapped rotation of the band line about the rod axis, measured
in the rod's own frame (the right gripper frame; the rod is its z axis), over 2 pi. The band
line runs from where the band meets the rod to the tool. A taut band that does not slip on
the rod is laid down by exactly this relative rotation. The design notes speak of the rod
turning about the band line; for a stirring (cone) motion of the rod around a fixed band line
the two agree: one turn per cycle. The relative rotation also stays right when the hand
orbits and the band line moves with it, and when the rod spins on its own axis like a spool.
The azimuth of a cone around a moving line would not: it counts a precessing band line short.
Positive ``phi`` is a right-handed turn of the band line about the rod axis. It is clipped
at 0, since unwinding below the hooked band is not modelled.
"""
from __future__ import annotations

import numpy as np

from ..vec3 import cross
from . import scene
from .gli import gli
from .state import BandState


class WindingWorld:
    """Winding progress driven by the gripper poses.

    Parameters
    ----------
    geom : scene geometry.
    phi0 : initial winding progress, turns (0: hooked, not yet wound).
    """

    def __init__(self, geom: scene.SceneGeometry, phi0: float = 0.0) -> None:
        self.geom = geom
        self.phi = float(phi0)
        self._azimuth: float | None = None

    def band_line(self, right_pose: np.ndarray, left_pose: np.ndarray) -> np.ndarray:
        """Unit vector from where the band meets the rod to the tool, (3,)."""
        base, u = scene.rod_axis(right_pose, self.geom)
        contact = base + self.geom.hook_position_m * u
        line = scene.tool_points(left_pose, self.geom).mean(axis=0) - contact
        return line / np.linalg.norm(line)

    def _advance(self, right_pose: np.ndarray, line: np.ndarray) -> None:
        frame = scene.object_frame(right_pose, self.geom)
        u, ref = frame[:, 2], frame[:, 0]
        perp = line - np.dot(line, u) * u
        if np.linalg.norm(perp) < 1e-9:      # band line along the rod: azimuth undefined
            return
        azimuth = float(np.arctan2(np.dot(cross(ref, perp), u), np.dot(ref, perp)))
        if self._azimuth is not None:
            step = (azimuth - self._azimuth + np.pi) % (2 * np.pi) - np.pi
            self.phi = max(self.phi + step / (2 * np.pi), 0.0)
        self._azimuth = azimuth

    link_frames: tuple[str, ...] = ()       # the grippers are all it needs

    def update(self, right_pose: np.ndarray, left_pose: np.ndarray, t_s: float = 0.0,
               links=None) -> BandState:
        """Advance the winding by the motion since the last call and return the new state
        (the :class:`~klwind_ros.core.band.world.BandWorld` interface; a kinematic world
        needs neither time nor other links, so ``t_s`` and ``links`` are unused)."""
        self._advance(right_pose, self.band_line(right_pose, left_pose))
        return self.state(right_pose, left_pose)

    def state(self, right_pose: np.ndarray, left_pose: np.ndarray) -> BandState:
        """Band, rod, GLI, hand distance and events at the current ``phi`` (no advance)."""
        band = scene.band_polygon(right_pose, left_pose, self.phi, self.geom)
        rod = scene.rod_polyline(right_pose, self.geom)
        return BandState(
            band=band, rod=rod, gli=gli(band, rod, closed_a=True),
            hand_distance_m=scene.hand_distance(right_pose, left_pose),
            events=scene.compatibility_events(band, right_pose, left_pose, self.geom),
            winding_turns=self.phi)


def wind(right: np.ndarray, left: np.ndarray, geom: scene.SceneGeometry, kin
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """A right-arm path (N, 7) through the winding world from the hooked band, the left arm
    held at ``left`` (7,), with ``kin`` (:class:`~klwind_ros.core.robot.kinematics.
    BaxterKinematics`): winding progress (turns), GLI and hand distance (m) per sample, (N,)
    each, and the events as (index, event) pairs (the teachers' and the interpolation's
    pass through this world)."""
    n = len(right)
    world = WindingWorld(geom)
    phi, gli, hand, events = np.empty(n), np.empty(n), np.empty(n), []
    for i in range(n):
        pr, pl = kin.gripper_poses(right[i], left)
        state = world.update(pr, pl)
        phi[i], gli[i], hand[i] = state.winding_turns, state.gli, state.hand_distance_m
        events += [(i, e) for e in state.events]
    return phi, gli, hand, events
