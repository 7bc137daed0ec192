"""Whether a physics winding is a property of the band or of its resolution (issue 29).

A result of the physics world counts only when it holds at the chosen band resolution and at
two finer ones. :func:`run_manoeuvre` runs the physics teacher's manoeuvre, nominal (no start
or parameter noise), with the band at a given resolution and nothing else changed, and
reports what the band did: the GLI after the first winding and at the end, the winding count
by a strict rule (:func:`strict_count`), the largest edge strain, the events. The bench
``bench/physics_convergence.py`` tabulates it; docs/physics_world.md has the figures.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..core.band.physics import (PhysicsSettings, PhysicsWorld, Resolution, Start, edge_strain,
                                 rest_loop_m)
from ..core.band.scene import SceneGeometry
from ..core.robot.kinematics import BaxterKinematics
from .plunge import Winding, winding_path
from .plunge_teacher import PhysicsTeacherSetup, generate

#: a count holds only within this of its level (the paper's tolerance on w_T - w_ref)
COUNT_TOLERANCE = 0.15
#: seconds of GLI whose median is read as a plateau's value
PLATEAU_S = 0.2


def strict_count(gli_start: float, gli_end: float, levels: list[float]) -> int | None:
    """The winding count of a run from ``gli_start`` to ``gli_end``: the n whose rise
    ``levels[n] - levels[0]`` lies within COUNT_TOLERANCE of the run's, or None when it is
    between levels (a drape, a partial wrap). The planner's nearest-level rule would call a
    strand draped over the head (2.43 against levels 1.84 and 2.81) two windings. Rises,
    not levels: a helix started round the object lies elsewhere along it than a wrap the
    manoeuvre made, and its GLI differs by a few hundredths (0.85 hooked at home against the
    plunge's 0.92, 48 nodes)."""
    rise = gli_end - gli_start
    for n, level in enumerate(levels):
        if abs(rise - (level - levels[0])) <= COUNT_TOLERANCE:
            return n
    return None


@dataclass
class ManoeuvreResult:
    """What the band did along one nominal manoeuvre (see :func:`run_manoeuvre`)."""

    turns: int
    hand_m: float
    resolution: str
    start: str
    gli_start: float
    gli_first: float            # at the end of the first plunge
    gli_end: float
    count: int | None
    max_strain: float           # largest edge strain over the run (length / rest - 1)
    events: list
    simulated_s: float
    wall_s: float
    problems: list              # the physics teacher's screening of the run

    @property
    def realtime_factor(self) -> float:
        return self.simulated_s / self.wall_s

    def as_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out['realtime_factor'] = self.realtime_factor
        return out


def run_manoeuvre(turns: int, hand_m: float, resolution: Resolution, geom: SceneGeometry,
                  physics: PhysicsSettings, winding: Winding, left: np.ndarray,
                  home: np.ndarray, levels: list[float], kin: BaxterKinematics | None = None,
                  start: Start | str = Start.HOOKED) -> ManoeuvreResult:
    """The physics teacher's manoeuvre for ``turns`` windings, nominal, ending at hand
    distance ``hand_m``, with the band at ``resolution`` and started as ``start``;
    ``levels`` (hooked, one winding, two: :func:`measured_levels` at the same resolution)
    for :func:`strict_count`, whose count is then the windings the manoeuvre added."""
    from .plunge_teacher import check
    kin = kin or BaxterKinematics()
    physics = resolution.apply(physics)
    setup = dataclasses.replace(PhysicsTeacherSetup(), start_noise_rad=0.0, param_noise=0.0)
    t0 = time.perf_counter()
    demo = generate(0, geom, physics, winding, kin, left, home, (hand_m, hand_m), setup, turns,
                    start)
    wall = time.perf_counter() - t0
    first_times, *_ = winding_path(kin, home, left, geom, physics.peg_offset_m,
                                   physics.peg_axis, winding, 1, home_q=home,
                                   speed_margin=setup.speed_margin)
    t, g = demo.t_s, demo.gli
    n = max(int(round(PLATEAU_S * 100.0)), 1)
    k = int(np.searchsorted(t, first_times[-1]))
    strain = edge_strain(demo.band, rest_loop_m(geom, physics))
    begin, end = float(np.median(g[:n])), float(np.median(g[-n:]))
    return ManoeuvreResult(turns, float(hand_m), resolution.label, Start(start).value, begin,
                           float(np.median(g[max(k - n, 0):k + 1])), end,
                           strict_count(begin, end, levels), float(strain.max()),
                           sorted({e for _, e in demo.events}), float(t[-1]), wall,
                           check(demo, kin))


def measured_levels(geom: SceneGeometry, physics: PhysicsSettings, left: np.ndarray,
                    home: np.ndarray, kin: BaxterKinematics | None = None,
                    settle_s: float = 1.0) -> list[float]:
    """The GLI of the band started hooked, wound once and wound twice (a helix round the
    object, :class:`~klwind_ros.core.band.physics.Start`) held at ``home`` for ``settle_s``:
    the levels a count is read against, measured in the same world, not taken from the
    manoeuvre being judged."""
    from ..core.band.world import advance
    kin = kin or BaxterKinematics()
    out = []
    for start in (Start.HOOKED, Start.WOUND1, Start.WOUND2):
        world = PhysicsWorld(geom, physics, start)
        gli = []
        for t in np.arange(0.0, settle_s + 1e-9, 0.01):
            gli.append(advance(world, kin, home, left, float(t)).gli)
        out.append(float(np.median(gli[-int(PLATEAU_S * 100):])))
    return out
