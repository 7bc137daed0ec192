"""What both teacher stand-ins share: the teaching scene, the demonstration record, the
stirring cone, and the IK and winding-world pass that turns a task-space path into a checked
demonstration (:func:`execute`, :func:`check`). The scripted teacher (:mod:`.teacher`) and the
second demonstrator (:mod:`.human`) each build their own path and hand it here, so neither
imports the other."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.band.scene import SceneGeometry
from ..core.band.winding import wind
from ..core.robot.ik import ArmIK
from ..core.robot.kinematics import BaxterKinematics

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


def cruise(x: np.ndarray, ramp: float = 0.3) -> np.ndarray:
    """Progress 0 -> 1 over x in [0, 1] at a steady speed with raised-cosine ramps of
    ``ramp`` at either end: its peak speed is 1/(1 - ramp) of the mean (min-jerk: 1.875)."""
    x = np.clip(x, 0.0, 1.0)
    ramp_in = np.minimum(x, ramp)
    ramp_out = np.maximum(x - (1 - ramp), 0.0)
    area = (ramp_in / 2 - ramp / (2 * np.pi) * np.sin(np.pi * ramp_in / ramp)
            + np.clip(x - ramp, 0.0, 1 - 2 * ramp)
            + ramp_out / 2 + ramp / (2 * np.pi) * np.sin(np.pi * ramp_out / ramp))
    return area / (1 - ramp)


def tremor(rng: np.random.Generator, t: np.ndarray, amplitude: float, dims: int) -> np.ndarray:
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


def cone_direction(alpha_rad, psi_rad) -> np.ndarray:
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
    directions = cone_direction(np.radians(cone_deg), np.linspace(0, 2 * np.pi, 12, False))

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
