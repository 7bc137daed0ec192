"""A stand-in for the human teacher: right-arm demonstrations that wind the band twice.

Each demonstration, about 10 s, is built like this:

1. hold the common start pose (the band hooked on the rod);
2. approach: move the wrist up or down to the height of this demonstration, which sets the
   hand distance;
3. stir one turn: the rod direction circles a cone around the vertical through the wrist,
   which winds the band once (the winding world);
4. pause, while the wrist drifts by up to 1 cm;
5. stir the second turn;
6. hold.

All demonstrations start from the same pose and branch out to their heights, as a teacher's
trials start from the same home pose. So the free dynamics has one start and a branch per
hand distance, and the planner picks the branch its running cost asks for. In a set
(:func:`generate_set`) the hand distances are stratified over HAND_RANGE_M (0.18 to 0.50 m).
The seed draws the timing, the cone angle, the hand distance within its stratum, and a small,
smooth tremor. The wrist centre (the w1 joint) and the rod direction are the IK task
(:mod:`klwind_ros.core.ik`), with a posture task in the null space. The right arm's w1 joint
stays clear of its limits when the wrist stirs rather than the whole arm. Joint positions are
quantised to 2^-12 rad (0.24 mrad), about the resolution of Baxter's joint sensors.
Velocities are the central differences of the positions.
Every sample is checked: joints inside the URDF limits, speeds below the URDF velocity limits,
no slack or contact-loss event in the winding world.
"""
from __future__ import annotations

from enum import Enum

import numpy as np

from ..core.band.scene import SceneGeometry
from ..core.robot.ik import ArmIK
from ..core.robot.kinematics import BaxterKinematics
from .moves import min_jerk
from .stirring import (
    HAND_RANGE_M,
    START_AZIMUTH_RAD,
    START_CONE_DEG,
    Demonstration,
    TeacherSetup,
    check,
    cone_direction,
    cruise,
    execute,
    tremor,
    wrist_height_for,
)


def generate(seed: int, geom: SceneGeometry, setup: TeacherSetup = TeacherSetup(),
             kin: BaxterKinematics | None = None,
             hand_range_m: tuple = HAND_RANGE_M) -> Demonstration:
    """One demonstration from ``seed`` (deterministic), winding at a hand distance drawn
    from ``hand_range_m`` (m)."""
    kin = kin or BaxterKinematics()
    rng = np.random.default_rng(seed)
    p = {
        'start_hold_s': rng.uniform(0.3, 0.5),
        'approach_s': rng.uniform(0.6, 0.8),
        'turn1_s': rng.uniform(3.0, 3.6),
        'pause_s': rng.uniform(0.8, 1.2),
        'turn2_s': rng.uniform(3.0, 3.6),
        'cone_deg': rng.uniform(20.0, 27.0),
        'hand_target_m': rng.uniform(*hand_range_m),
    }
    p['wrist_dz1_m'] = wrist_height_for(p['hand_target_m'], p['cone_deg'], kin, setup)
    # a small change of height between the turns, as a teacher's hand drifts
    p['wrist_dz2_m'] = p['wrist_dz1_m'] + rng.uniform(-0.01, 0.01)
    p['psi0_rad'] = START_AZIMUTH_RAD
    p['end_hold_s'] = max(0.4, 10.0 + rng.uniform(-0.3, 0.3) - p['start_hold_s']
                          - p['approach_s'] - p['turn1_s'] - p['pause_s'] - p['turn2_s'])
    duration = (p['start_hold_s'] + p['approach_s'] + p['turn1_s'] + p['pause_s']
                + p['turn2_s'] + p['end_hold_s'])
    n = int(round(duration * setup.rate_hz))
    t = np.arange(n) / setup.rate_hz
    t0 = p['start_hold_s']
    t1 = t0 + p['approach_s']
    t2 = t1 + p['turn1_s']
    t3 = t2 + p['pause_s']
    t4 = t3 + p['turn2_s']
    psi = p['psi0_rad'] + 2 * np.pi * (cruise((t - t1) / (t2 - t1))
                                       + cruise((t - t3) / (t4 - t3)))
    approach = min_jerk((t - t0) / (t1 - t0))
    dz = (p['wrist_dz1_m'] * approach
          + (p['wrist_dz2_m'] - p['wrist_dz1_m']) * min_jerk((t - t2) / (t3 - t2)))
    cone = START_CONE_DEG + (p['cone_deg'] - START_CONE_DEG) * approach
    alpha = np.radians(cone) + tremor(rng, t, np.radians(0.8), 1)[:, 0]

    ik = ArmIK(kin, 'right', setup.right_base, position_frame='right_w1')
    wrist0, _ = ik.forward(np.asarray(setup.right_base))
    wrist = wrist0 + dz[:, None] * np.array([0.0, 0.0, 1.0]) + tremor(rng, t, 0.002, 3)
    u = cone_direction(alpha, psi)
    demo = execute(seed, t, wrist, u, geom, setup, kin, p)
    p['duration_s'] = duration
    return demo


class Style(str, Enum):
    """Who teaches: the scripted teacher of this module, or the second demonstrator of
    :mod:`.human` (varied start, speed, pauses, drifting height, tremor)."""

    SCRIPTED = 'scripted'
    HUMAN = 'human'


def _generator(style: Style):
    if Style(style) is Style.HUMAN:
        from .human import generate as human
        return human
    return generate


def _teach(args):
    """One demonstration and its check (for a worker process)."""
    seed, geom, setup, part, style = args
    kin = BaxterKinematics()
    demo = _generator(style)(seed, geom, setup, kin, part)
    return demo, check(demo, kin)


def generate_set(count: int, geom: SceneGeometry, base_seed: int = 0,
                 setup: TeacherSetup = TeacherSetup(), max_tries: int = 100,
                 progress=None, indices=None, workers: int | None = None,
                 style: Style = Style.SCRIPTED) -> list[Demonstration]:
    """``count`` demonstrations that pass :func:`check`, from seeds base_seed, base_seed + 1,
    ... With the scripted style the j-th winds at a hand distance in the middle half of the
    j-th of ``count`` equal parts of HAND_RANGE_M, so the set covers the range evenly; with
    the human style every member draws its hand distance from all of HAND_RANGE_M (a set
    nobody laid out).
    A teacher redoes a demonstration that fails; here the next seed is drawn for the same
    part (the seeds used are in each demonstration's ``seed``), so the set is deterministic.
    ``indices`` (default: all) makes only those members of the set, the first from
    base_seed: with the seed demos.json lists for member j, ``indices=[j]`` remakes it.

    The IK is the slow part: ``workers`` processes (default: one per core, at most 4) teach
    the members at the seeds they get if none fails, all at once; the seeds are then walked in
    order as above, and a member whose seed moved (after a failure) is taught again. The set
    is the same, bit for bit, as one process makes."""
    import os
    from concurrent.futures import ProcessPoolExecutor
    edges = np.linspace(*HAND_RANGE_M, count + 1)
    width = edges[1] - edges[0]
    todo = list(range(count) if indices is None else indices)
    if any(not 0 <= j < count for j in todo):
        raise ValueError(f'indices {todo} are not all in [0, {count})')

    def part(j):
        if Style(style) is Style.HUMAN:
            return tuple(float(h) for h in HAND_RANGE_M)
        return (float(edges[j] + width / 4), float(edges[j + 1] - width / 4))
    make = _generator(style)
    workers = min(os.cpu_count() or 1, 4) if workers is None else max(int(workers), 1)
    taught = {}
    if workers > 1 and len(todo) > 1:
        guesses = [(base_seed + k, j) for k, j in enumerate(todo)]
        with ProcessPoolExecutor(workers) as pool:
            results = pool.map(_teach, [(seed, geom, setup, part(j), style)
                                        for seed, j in guesses])
            taught = dict(zip(guesses, results))
    kin = None

    def attempt(seed, j):
        nonlocal kin
        if (seed, j) in taught:
            return taught.pop((seed, j))
        kin = kin or BaxterKinematics()
        demo = make(seed, geom, setup, kin, part(j))
        return demo, check(demo, kin)
    return redo_failed(todo, attempt, base_seed, max_tries, progress)


def redo_failed(todo, attempt, base_seed: int, max_tries: int, progress=None) -> list:
    """The members ``todo`` of a set in order, each from ``attempt(seed, j)`` -> (demo,
    problems) with seeds base_seed, base_seed + 1, ...: a member whose demonstration has
    problems is redone with the next seed, as a teacher redoes a failed one, so the set is
    deterministic. ``progress(demo, problems)`` hears every attempt; RuntimeError after
    ``max_tries`` seeds."""
    demos, seed = [], base_seed
    while len(demos) < len(todo):
        if seed - base_seed >= max_tries:
            raise RuntimeError(f'only {len(demos)} of {len(todo)} demonstrations passed in '
                               f'{max_tries} tries')
        demo, problems = attempt(seed, todo[len(demos)])
        if progress is not None:
            progress(demo, problems)
        if not problems:
            demos.append(demo)
        seed += 1
    return demos
