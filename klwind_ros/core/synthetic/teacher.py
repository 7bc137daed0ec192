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

from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..band.scene import SceneGeometry
from ..band.winding import WindingWorld
from ..robot.ik import ArmIK
from ..robot.kinematics import BaxterKinematics
from .moves import min_jerk as _min_jerk

# Found by a search over right-arm configurations for a cone sweep with wide joint margins
# (see docs/winding_world.md): the hand points down, the forearm is about 70 degrees from
# the vertical, w1 near the middle of its range.
RIGHT_BASE = (0.964, -0.994, 0.119, 1.753, -0.089, 0.817, 0.0)
CONE_AXIS = (0.0, 0.0, -1.0)
QUANTUM_RAD = 2.0 ** -12


def quantise(x: np.ndarray) -> np.ndarray:
    """``x`` on the 2^-12 rad grid, with no negative zero: a joint at 0 whose IK solution is
    -1e-12 on one machine and +1e-12 on another is the same sample, byte for byte."""
    return np.round(np.asarray(x, dtype=float) / QUANTUM_RAD) * QUANTUM_RAD + 0.0
#: Every demonstration starts here: wrist at the base pose, rod tilted START_CONE_DEG from the
#: cone axis at azimuth START_AZIMUTH_RAD (the band hooked, GLI at its hooked level).
START_CONE_DEG = 23.0
START_AZIMUTH_RAD = 0.0
#: That start pose of the right arm (the IK solution, to 1e-4 rad, hand distance 0.291 m) and
#: the left arm holding the tool are ``start_right`` and ``left_hold`` in config/poses.yaml:
#: the mock Baxter starts there by default.
#: Hand distances the demonstrations wind at, m: around the paper's H_ref grid (0.20, 0.35,
#: 0.45 m). The start pose has 0.29 m.
HAND_RANGE_M = (0.18, 0.50)


@dataclass(frozen=True)
class TeacherSetup:
    """Fixed parts of the teaching scene."""

    right_base: tuple = RIGHT_BASE
    tool_position_m: tuple = (0.633, -0.105, -0.20)   # left gripper origin, base frame
    tool_direction: tuple = (0.0, -0.7071067811865476, -0.7071067811865476)  # approach axis
    left_seed: tuple = (-0.493, -0.078, -0.599, 1.389, -0.382, 0.477, 0.0)
    rate_hz: float = 1000.0


@dataclass
class Demonstration:
    """One demonstration as arrays (times in s from its start, angles in rad)."""

    seed: int
    t_s: np.ndarray               # (N,)
    right: np.ndarray             # (N, 7)
    right_velocity: np.ndarray    # (N, 7)
    left: np.ndarray              # (7,), held
    phi: np.ndarray | None        # (N,) winding progress, turns (None: a physics band)
    gli: np.ndarray               # (N,)
    hand_distance_m: np.ndarray   # (N,)
    events: list                  # (index, event) pairs
    params: dict
    band_index: np.ndarray | None = None   # (M,) samples where a physics band was computed
    band: np.ndarray | None = None         # (M, n, 3) and its polygons there, m


def _cruise(x: np.ndarray, ramp: float = 0.3) -> np.ndarray:
    """Progress 0 -> 1 over x in [0, 1] at a steady speed with raised-cosine ramps of
    ``ramp`` at either end: its peak speed is 1/(1 - ramp) of the mean (min-jerk: 1.875)."""
    x = np.clip(x, 0.0, 1.0)
    ramp_in = np.minimum(x, ramp)
    ramp_out = np.maximum(x - (1 - ramp), 0.0)
    area = (ramp_in / 2 - ramp / (2 * np.pi) * np.sin(np.pi * ramp_in / ramp)
            + np.clip(x - ramp, 0.0, 1 - 2 * ramp)
            + ramp_out / 2 + ramp / (2 * np.pi) * np.sin(np.pi * ramp_out / ramp))
    return area / (1 - ramp)


def _tremor(rng: np.random.Generator, t: np.ndarray, amplitude: float, dims: int) -> np.ndarray:
    """Smooth, small random motion: a few sines between 0.3 and 2 Hz, (N, dims)."""
    out = np.zeros((len(t), dims))
    for _ in range(3):
        f = rng.uniform(0.3, 2.0, dims)
        ph = rng.uniform(0, 2 * np.pi, dims)
        out += np.sin(2 * np.pi * f * t[:, None] + ph)
    return amplitude * out / 3


def left_arm_pose(kin: BaxterKinematics, setup: TeacherSetup) -> np.ndarray:
    """The left arm joints that hold the tool at ``setup.tool_position_m``."""
    ik = ArmIK(kin, 'left', setup.left_seed)
    r = ik.solve(setup.left_seed, setup.tool_position_m, setup.tool_direction, iterations=300)
    if r.position_error_m > 1e-4 or r.direction_error_rad > 1e-3:
        raise ValueError(f'tool pose {setup.tool_position_m} is out of the left arm\'s reach '
                         f'({r.position_error_m:.3f} m off)')
    return r.q


def _cone_direction(alpha_rad, psi_rad) -> np.ndarray:
    """Rod direction on the stirring cone: alpha from CONE_AXIS at azimuth psi, (..., 3)."""
    alpha, psi = np.asarray(alpha_rad)[..., None], np.asarray(psi_rad)[..., None]
    c = np.asarray(CONE_AXIS)
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.cross(c, e1)
    return np.cos(alpha) * c + np.sin(alpha) * (np.cos(psi) * e1 + np.sin(psi) * e2)


def wrist_height_for(hand_m: float, cone_deg: float, kin: BaxterKinematics,
                     setup: TeacherSetup = TeacherSetup(), tolerance_m: float = 5e-4) -> float:
    """Wrist height above the start pose, m, at which a turn on a cone of ``cone_deg`` keeps
    the hand distance at ``hand_m`` on average (bisection; hand distance grows with height
    over the teacher's range, 0.15 to 0.52 m for -0.25 to 0.25 m)."""
    ik = ArmIK(kin, 'right', setup.right_base, position_frame='right_w1')
    wrist0, _ = ik.forward(np.asarray(setup.right_base))
    left = left_arm_pose(kin, setup)
    directions = _cone_direction(np.radians(cone_deg), np.linspace(0, 2 * np.pi, 12, False))

    def mean_hand(dz):
        q, hands = np.asarray(setup.right_base, dtype=float), []
        for u in directions:
            q = ik.solve(q, wrist0 + [0.0, 0.0, dz], u, iterations=40, tolerance=1e-7).q
            hands.append(kin.hand_distance(q, left))
        return np.mean(hands)

    lo, hi = -0.25, 0.25
    if not mean_hand(lo) <= hand_m <= mean_hand(hi):
        raise ValueError(f'hand distance {hand_m} m is outside the teacher\'s reach '
                         f'({mean_hand(lo):.3f} to {mean_hand(hi):.3f} m)')
    while hi - lo > tolerance_m:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mean_hand(mid) < hand_m else (lo, mid)
    return 0.5 * (lo + hi)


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
    psi = p['psi0_rad'] + 2 * np.pi * (_cruise((t - t1) / (t2 - t1))
                                       + _cruise((t - t3) / (t4 - t3)))
    approach = _min_jerk((t - t0) / (t1 - t0))
    dz = (p['wrist_dz1_m'] * approach
          + (p['wrist_dz2_m'] - p['wrist_dz1_m']) * _min_jerk((t - t2) / (t3 - t2)))
    cone = START_CONE_DEG + (p['cone_deg'] - START_CONE_DEG) * approach
    alpha = np.radians(cone) + _tremor(rng, t, np.radians(0.8), 1)[:, 0]

    ik = ArmIK(kin, 'right', setup.right_base, position_frame='right_w1')
    wrist0, _ = ik.forward(np.asarray(setup.right_base))
    wrist = wrist0 + dz[:, None] * np.array([0.0, 0.0, 1.0]) + _tremor(rng, t, 0.002, 3)
    u = _cone_direction(alpha, psi)
    demo = execute(seed, t, wrist, u, geom, setup, kin, p)
    p['duration_s'] = duration
    return demo


def execute(seed: int, t: np.ndarray, wrist: np.ndarray, u: np.ndarray, geom: SceneGeometry,
            setup: TeacherSetup, kin: BaxterKinematics, p: dict) -> Demonstration:
    """A demonstration from its task-space path: the IK of the wrist centre ``wrist`` (N, 3)
    and rod direction ``u`` (N, 3) from the base pose, sample by sample, the joints
    quantised, velocities by central differences, and the winding world's GLI, hand distance
    and events along it. ``p`` (the parameters) gets the IK's worst error."""
    n = len(t)
    ik = ArmIK(kin, 'right', setup.right_base, position_frame='right_w1')
    q = np.asarray(setup.right_base, dtype=float)
    right = np.empty((n, 7))
    worst = 0.0
    for i in range(n):
        r = ik.solve(q, wrist[i], u[i], iterations=40 if i == 0 else 8, tolerance=1e-7)
        q = r.q
        right[i] = q
        worst = max(worst, r.position_error_m, r.direction_error_rad)
    right = quantise(right)
    velocity = np.gradient(right, t, axis=0)
    velocity = quantise(velocity)
    left = quantise(left_arm_pose(kin, setup))
    p['ik_worst_error'] = worst

    phi, gli, hand, events = wind(right, left, geom, kin)
    return Demonstration(seed, t, right, velocity, left, phi, gli, hand, events, p)


def wind(right: np.ndarray, left: np.ndarray, geom: SceneGeometry, kin: BaxterKinematics
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """A right-arm path (N, 7) through the winding world from the hooked band, the left arm
    held at ``left`` (7,): winding progress (turns), GLI and hand distance (m) per sample,
    (N,) each, and the events as (index, event) pairs."""
    n = len(right)
    world = WindingWorld(geom)
    phi, gli, hand, events = np.empty(n), np.empty(n), np.empty(n), []
    for i in range(n):
        pr, pl = kin.gripper_poses(right[i], left)
        state = world.update(pr, pl)
        phi[i], gli[i], hand[i] = state.winding_turns, state.gli, state.hand_distance_m
        events += [(i, e) for e in state.events]
    return phi, gli, hand, events


def check(demo: Demonstration, kin: BaxterKinematics, max_gli_step: float = 0.02) -> list[str]:
    """What makes a demonstration unusable (empty if none): limits, speed, events, GLI jumps,
    and whether it reaches two windings."""
    problems = []
    lim = kin.arm_limits('right')
    if not np.all(lim.contains(demo.right)):
        problems.append('joint outside the URDF limits')
    speed = np.abs(demo.right_velocity).max(axis=0)
    if np.any(speed > lim.velocity):
        over = [f'{n} {s:.2f} rad/s' for n, s, v in zip(lim.names, speed, lim.velocity) if s > v]
        problems.append('faster than the URDF velocity limit: ' + ', '.join(over))
    if demo.events:
        problems.append(f'{len(demo.events)} compatibility events, first {demo.events[0]}')
    rise = demo.gli[-1] - demo.gli[0]
    step = np.abs(np.diff(demo.gli[::10])).max()
    if step > max_gli_step * rise:
        problems.append(f'GLI step {step:.3f} over 10 ms exceeds {max_gli_step:.0%} of its rise')
    if not 1.9 < demo.phi[-1] < 2.1:
        problems.append(f'winds {demo.phi[-1]:.2f} turns, not 2')
    if demo.params['ik_worst_error'] > 1e-3:
        problems.append(f'IK error {demo.params["ik_worst_error"]:.1e}')
    return problems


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
