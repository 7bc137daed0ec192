"""One interface for the band worlds: gripper poses in, band state out.

A world turns the two gripper poses (4 x 4, robot base frame, m) at a time into the state of
the band: its polygon, the object polyline, their GLI, the hand distance and the events that
break the paper's compatibility constraint. The mock Baxter node and the core closed loop
(:mod:`klwind_ros.core.simulation`) hold a world and call :meth:`BandWorld.update` with the
poses the forward kinematics gives for the arm joints; neither knows which world it holds.
A new world (a physics band) implements the protocol and registers a :class:`WorldKind`.
"""
from __future__ import annotations

import enum
from typing import Protocol

import numpy as np

from .scene import SceneGeometry
from .state import BandState


class WorldKind(str, enum.Enum):
    """The band worlds there are."""

    KINEMATIC = 'kinematic'     # the winding world: the paper's taut-band assumption
    PHYSICS = 'physics'         # a MuJoCo elastic band (core.band.physics)

    @classmethod
    def parse(cls, text: str) -> 'WorldKind':
        try:
            return cls(text)
        except ValueError:
            raise ValueError(f'{text!r} is not one of {[k.value for k in cls]}') from None


class BandWorld(Protocol):
    """What the nodes and the simulation need of a band world.

    ``link_frames`` names the URDF frames, beyond the two grippers, whose poses the world
    needs (a physics world: the links it gives collision geometry); :func:`advance` computes
    them from the arm joints and hands them to ``update`` as ``links``.
    """

    geom: SceneGeometry
    link_frames: tuple[str, ...]

    def update(self, right_pose: np.ndarray, left_pose: np.ndarray, t_s: float,
               links: dict[str, np.ndarray] | None = None) -> BandState:
        """Advance to time ``t_s`` (s, non-decreasing) with the grippers at these poses."""


def advance(world: BandWorld, kin, right_q, left_q, t_s: float) -> BandState:
    """Advance ``world`` to time ``t_s`` with the arms at joints ``right_q``, ``left_q``
    (7,), rad: the forward kinematics of the grippers and of the world's ``link_frames``."""
    frames = ('right_gripper', 'left_gripper') + tuple(world.link_frames)
    poses = kin.frame_poses(frames, right=right_q, left=left_q)
    links = dict(zip(frames[2:], poses[2:])) if world.link_frames else None
    return world.update(poses[0], poses[1], t_s, links)


class BandClock:
    """When a world that follows a stream of joint states advances: at the first sample at
    or after each multiple of the band period, in integer nanoseconds of the stream's own
    time, so that mock_baxter's replay and a teacher that simulates the replay ahead pick the
    same samples. (A float sum of periods drifts by ulps, and now and then put a band sample
    on the joint state after the one it was due at.)"""

    def __init__(self, period_s: float) -> None:
        self.period_ns = int(round(period_s * 1e9))
        self.next_ns = 0

    def due(self, t_ns: int) -> bool:
        """Whether the sample at ``t_ns`` (ns from the stream's start) advances the world."""
        if t_ns < self.next_ns:
            return False
        self.next_ns += self.period_ns
        return True


def make_world(kind: WorldKind | str, geom: SceneGeometry, physics=None,
               start: str = 'hooked', tug=None) -> BandWorld:
    """A band world of the given kind on the scene ``geom``. ``physics``: the physics
    settings (default: the ``physics:`` section of config/scene.yaml); ``start``: how the band
    starts in the physics world ('hooked', 'wound1', 'wound2'); ``tug``: a pull on the physics
    band's outer turn (:class:`~klwind_ros.core.band.physics.BandTug`; ValueError in the
    kinematic world, whose band cannot be pulled)."""
    kind = WorldKind.parse(kind) if isinstance(kind, str) else kind
    if kind is WorldKind.KINEMATIC and tug is not None:
        raise ValueError('a band tug needs the physics world (world:=physics)')
    if kind is WorldKind.KINEMATIC:
        from .winding import WindingWorld
        return WindingWorld(geom, phi0=float(('hooked', 'wound1', 'wound2').index(start)))
    from ...files import config_path
    from .physics import PhysicsWorld, load_physics
    if physics is None:
        physics = load_physics(config_path('scene.yaml'))
    return PhysicsWorld(geom, physics, start, tug=tug)
