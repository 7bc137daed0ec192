"""Scripted right-arm motions for the physics world's checks: hold, change the hand distance,
point the object's tip at the tool.

The holding family puts the right gripper straight above the left gripper at the wanted hand
distance, with the object horizontal and pointing forward and to the right, at right angles
to the band: a taut band then rests on it (a band whose line runs along the object slides off
its tip, ../shared/docs/physics-band.md). Joints come from the arm IK, each pose seeded with
the last, so a path is continuous.
"""
from __future__ import annotations

import numpy as np

from ..core.robot.ik import ArmIK
from ..core.robot.kinematics import BaxterKinematics


def min_jerk(x: np.ndarray) -> np.ndarray:
    """The minimum-jerk progress 0 -> 1 over x in [0, 1] (clipped): its peak speed is 1.875
    times the mean."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x * x)


#: the object's direction in the holding family: horizontal, forward and to the right
HOLD_DIRECTION = (np.sqrt(0.5), -np.sqrt(0.5), 0.0)


def holding_pose(kin: BaxterKinematics, hand_m: float, left_q, seed_q,
                 direction=HOLD_DIRECTION) -> np.ndarray:
    """Right-arm joints (7,) with the right gripper ``hand_m`` above the left gripper and
    the object along ``direction``; ValueError if the IK misses by more than 1 mm."""
    _, left_pose = kin.gripper_poses(seed_q, left_q)
    target = left_pose[:3, 3] + np.array([0.0, 0.0, hand_m])
    result = ArmIK(kin, 'right', seed_q).solve(seed_q, target, direction, iterations=300)
    if result.position_error_m > 1e-3 or result.direction_error_rad > 1e-3:
        raise ValueError(f'holding pose at {hand_m} m: out of reach (IK off by '
                         f'{result.position_error_m * 1000:.1f} mm)')
    return result.q


def hand_distance_path(kin: BaxterKinematics, schedule_m, left_q, seed_q,
                       seconds_per_leg: float = 2.0, rate_hz: float = 100.0,
                       hold_s: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """A path through the holding family along the hand distances ``schedule_m`` (m), each
    leg in ``seconds_per_leg`` with a minimum-jerk profile in the hand distance, then a hold;
    returns times (N,) s and right-arm joints (N, 7)."""
    schedule = [float(h) for h in schedule_m]
    q = holding_pose(kin, schedule[0], left_q, seed_q)
    times, path = [0.0], [q]
    n = max(int(round(seconds_per_leg * rate_hz)), 1)
    for h0, h1 in zip(schedule[:-1], schedule[1:]):
        for s in min_jerk(np.arange(1, n + 1) / n):
            q = holding_pose(kin, h0 + s * (h1 - h0), left_q, q)
            times.append(times[-1] + 1.0 / rate_hz)
            path.append(q)
    for _ in range(int(round(hold_s * rate_hz))):
        times.append(times[-1] + 1.0 / rate_hz)
        path.append(q)
    return np.array(times), np.array(path)


def tip_at_tool_path(kin: BaxterKinematics, left_q, seed_q, hand_m: float = 0.30,
                     peg_offset_m: float = 0.03, turn_s: float = 1.0, hold_s: float = 2.0,
                     rate_hz: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """From the holding pose at ``hand_m``, turn the object until its tip points at the
    tool's peg (``peg_offset_m`` beyond the left fingertips), then hold: the motion that lets
    a band slide off the tip. Returns times (N,) s and right-arm joints (N, 7)."""
    q = holding_pose(kin, hand_m, left_q, seed_q)
    right_pose, left_pose = kin.gripper_poses(q, left_q)
    peg = left_pose[:3, 3] + left_pose[:3, :3] @ np.array([0.0, 0.0, peg_offset_m])
    toward = peg - right_pose[:3, 3]
    toward /= np.linalg.norm(toward)
    ik = ArmIK(kin, 'right', q)
    path = [q] * int(round(0.5 * rate_hz))
    n = max(int(round(turn_s * rate_hz)), 1)
    for k in range(1, n + 1):
        a = k / n
        direction = (1 - a) * np.asarray(HOLD_DIRECTION) + a * toward
        q = ik.solve(q, right_pose[:3, 3], direction / np.linalg.norm(direction),
                     iterations=100).q
        path.append(q)
    path += [q] * int(round(hold_s * rate_hz))
    return np.arange(len(path)) / rate_hz, np.array(path)


def _window_excess(times: np.ndarray, v: np.ndarray, window_s: float, limit: float):
    """For a path at ``times`` (N + 1,) whose steps move at velocities ``v`` (N, J), at rest
    before and after: the factor (>= 1) by which each step must slow for no joint's velocity
    to change by more than ``limit`` * ``window_s`` within ``window_s`` (the measure of
    :func:`peak_acceleration`), and the largest excess."""
    n = len(v)
    vel = np.vstack([np.zeros((1, v.shape[1])), v, np.zeros((1, v.shape[1]))])
    start = np.concatenate([[-np.inf], times])          # of segment 0 (rest) .. n + 1 (rest)
    end = np.concatenate([times, [np.inf]])
    lo = np.searchsorted(times, start + window_s, side='right')
    hi = np.searchsorted(times, end + window_s, side='right')
    lo[0] = 0
    need, worst = np.ones(n + 2), 1.0
    for offset in range(int((hi - lo).max()) + 1):
        b = lo + offset
        ok = b <= hi
        a_idx = np.nonzero(ok)[0]
        over = np.abs(vel[b[ok]] - vel[a_idx]).max(axis=1) / (limit * window_s)
        bad = over > 1.0
        if not bad.any():
            continue
        worst = max(worst, float(over.max()))
        for first, last, o in zip(a_idx[bad], b[ok][bad], over[bad]):
            need[first:last + 1] = np.maximum(need[first:last + 1], np.sqrt(o) * 1.01)
    return need[1:-1], worst


def retime(path, velocity_limit, rate_hz: float = 100.0, speed_margin: float = 0.95,
           accel_limit: float | None = None, window_s: float = 0.05, rounds: int = 500
           ) -> np.ndarray:
    """Times (N,) s for the joint path ``path`` (N, J), starting at 0: each step lasts
    1 / ``rate_hz`` s, or longer where a joint would pass ``speed_margin`` of its
    ``velocity_limit`` (J,) rad/s; with ``accel_limit`` (rad/s^2), the steps are stretched
    further until no joint's velocity changes by more than ``accel_limit`` * ``window_s``
    within ``window_s`` (:func:`peak_acceleration`'s measure, the arm at rest before and
    after the path). Issue 29: a real controller follows a path only if its accelerations are
    bounded, and the corners where the speed limit starts to bind step the velocity. The
    positions are not changed, only when they are reached. ValueError if the stretching does
    not settle within ``rounds``."""
    path = np.asarray(path, dtype=float)
    step = np.diff(path, axis=0)
    dt = np.maximum((np.abs(step) / (speed_margin * np.asarray(velocity_limit))).max(axis=1),
                    1.0 / rate_hz)
    if accel_limit is not None and len(dt):
        # a little inside the limit: peak_acceleration samples the path at 1 kHz
        limit = 0.98 * float(accel_limit)
        for _ in range(rounds):
            times = np.concatenate([[0.0], np.cumsum(dt)])
            need, worst = _window_excess(times, step / dt[:, None], window_s, limit)
            if worst <= 1.0:
                break
            dt = dt * need
        else:
            raise ValueError(f'retime: accelerations above {accel_limit} rad/s^2 after '
                             f'{rounds} rounds')
    return np.concatenate([[0.0], np.cumsum(dt)])


def ik_path(kin: BaxterKinematics, q0, targets, full_pose: bool = True, rate_hz: float = 100.0,
            speed_margin: float = 0.95, accel_limit: float | None = None
            ) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Right-arm joints through ``targets`` (gripper position (3,) and rotation (3, 3), or
    with ``full_pose`` False position and approach direction (3,)), one every 1 / rate_hz s,
    each solved from the last: times (N + 1,) s (:func:`retime`: a step lasts longer where a
    joint would pass ``speed_margin`` of its URDF speed limit, or change its velocity faster
    than ``accel_limit``), joints (N + 1, 7) from ``q0``, and the worst IK error (m, rad) so
    that a caller can refuse a path the arm cannot follow."""
    ik = ArmIK(kin, 'right', q0)
    q = np.asarray(q0, dtype=float)
    path, worst = [q], (0.0, 0.0)
    for position, orientation in targets:
        r = (ik.solve_pose(q, position, orientation, iterations=30) if full_pose
             else ik.solve(q, position, orientation, iterations=30))
        q = r.q
        worst = (max(worst[0], r.position_error_m), max(worst[1], r.direction_error_rad))
        path.append(q)
    path = np.array(path)
    times = retime(path, kin.arm_limits('right').velocity, rate_hz, speed_margin, accel_limit)
    return times, path, worst


def peak_acceleration(times, path, window_s: float = 0.05, rate_hz: float = 1000.0
                      ) -> np.ndarray:
    """Per joint, the largest acceleration (rad/s^2) of the joint path ``path`` (N, J) at
    ``times`` (N,) s, averaged over ``window_s``: the velocity change across each window of
    the path resampled (linearly, as a position controller steps between samples) at
    ``rate_hz``. A corner of the path (a step in velocity) then counts as the step over the
    window, which is what a real controller that follows it within that time must deliver
    (issue 29: within 10 rad/s^2 over 50 ms)."""
    times, path = np.asarray(times, dtype=float), np.asarray(path, dtype=float)
    grid = np.arange(times[0], times[-1], 1.0 / rate_hz)
    q = np.column_stack([np.interp(grid, times, path[:, j]) for j in range(path.shape[1])])
    v = np.diff(q, axis=0) * rate_hz
    k = max(int(round(window_s * rate_hz)), 1)
    if len(v) <= k:
        return np.zeros(path.shape[1])
    return np.abs(v[k:] - v[:-k]).max(axis=0) / (k / rate_hz)
