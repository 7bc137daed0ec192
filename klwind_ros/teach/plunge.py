"""The plunge: a right-arm manoeuvre that winds a physical band once, and twice with the valve
(issue 16).

Found by reasoning about what the physics searches measured, then adjusted by measurement in
the physics world (``bench/studies/physics_search.py``; figures in docs/physics_world.md). It
needs the ``collared`` object (a collar that holds the existing wrap, a head on the free end) and a
fork on the left tool (two pegs ``fork_width_m`` apart that spread the band into a wide
loop). From the holding pose (object level, at right angles to the band, band hooked):

1. enter: the object turns to point down the band line at the tool, the hand straight above
   the fork's middle, its roll about its own axis fixed against the fork (``roll_at_deg``),
   so that where the arm starts changes only the way there (the band slides down to the
   collar);
2. roll: the object rolls about its own axis (190 deg); the strands cross between collar
   and fork, and as the roll goes on the crossing slides down over the head;
3. push: the hand goes down the band line and back (``push_m``; with the fork's pegs 8 cm
   beyond the left fingertips 0 to 10 cm all wind, so it is a margin, not a need);
4. roll back part of the way (``roll2_deg``; this also gives the wrist roll its range back);
5. up again, and back to the holding pose, level: the strand on the head's far side becomes
   a wrap;
6. hold.

A second winding (:class:`Winding`, ``turns=2``) needs the ``bladed`` object (a blade, a thin
plate across the rod, between collar and head). A plunge leaves its new wrap on the head's side
of the part nearest the head (docs/physics_world.md), here the blade, where a second plunge
cannot use it. So:

7. the valve: at the holding pose the object spins about its own axis until the blade's long
   side points down the band (``spin_deg``) and back: the wrap slides past the blade toward
   the hand, to the collar;
8. the second plunge, by way of the holding pose: pointing down, the blade holds that wrap as
   the collar held the first; rolled a quarter turn further (``roll_at_deg``), with the hand
   lower (the blade is further out than the collar), and rolled back less (``roll2_deg``), so
   that on the way up the wrist roll (w2) reaches its stop. Measured: the new wrap forms only
   when it does; ending the roll a few degrees short leaves a strand draped over the head.
   That part of the path is the arm at its joint limit, not a pose it reaches:
   :func:`winding_path` reports the IK error there apart from the rest.

At another hand distance H (:class:`PlungeByHand`, ``by_hand:`` in config/plunge.yaml): the
first plunge with its home at H and its settings on lines in H, least squares through plunges
that searches found winding once from a home at H, each converged at three band resolutions
(docs/physics_world.md, "Winding at another hand distance"). :class:`WindingByHand` is the
whole manoeuvre at H: that plunge, the valve and the second plunge on its own lines
(``by_hand_second:``), the wrist roll capped and every path retimed to ``motion:``'s
acceleration limit (docs/physics_world.md, "The manoeuvre at H").

Every pose goes through the arm's full-pose IK (:meth:`~klwind_ros.core.robot.ik.ArmIK.
solve_pose`, seeded with the last), and every step is stretched until each joint is within
its URDF speed limit, so the path is one the Baxter's right arm can execute.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields

import numpy as np
import pinocchio as pin

from ..core.band.scene import SceneGeometry, object_mount
from ..core.robot.kinematics import BaxterKinematics
from .moves import ik_path, min_jerk, retime

RATE_HZ = 100.0
SPEED_MARGIN = 0.95          # of the URDF velocity limits


def _check_numbers(settings, what: str) -> None:
    """ValueError unless every field of ``settings`` is a finite number and every ``*_s`` a
    duration > 0."""
    for f in fields(settings):
        value = getattr(settings, f.name)
        if isinstance(value, bool) or not (isinstance(value, (int, float))
                                           and math.isfinite(value)):
            raise ValueError(f'{what} {f.name}: a finite number, got {value!r}')
        if f.name.endswith('_s') and value <= 0:
            raise ValueError(f'{what} {f.name}: a duration > 0 s, got {value}')


@dataclass(frozen=True)
class Plunge:
    """The plunge's parameters (see the module docstring), angles in degrees."""

    hand_m: float = 0.30            # hand above the tool's peg while the object points down
    roll_deg: float = 190.0
    roll_s: float = 1.5
    push_m: float = 0.05            # down the band line
    push_s: float = 1.5
    roll2_deg: float = -90.0
    roll2_s: float = 1.5
    enter_s: float = 1.5
    leave_s: float = 1.5
    lean_deg: float = 0.0           # the pointing direction leaned toward one of the pegs
    roll_at_deg: float = 147.0      # pointing down: the object's x from the fork's spread
    hold_s: float = 1.0
    settle_s: float = 1.0           # from where the arm is to the home pose, when given
    settle_hold_s: float = 0.5      # ... and the band left to settle there

    def __post_init__(self) -> None:
        _check_numbers(self, 'plunge')
        if not 0.1 <= self.hand_m <= 0.6 or not 0.0 <= self.push_m < self.hand_m:
            raise ValueError(f'plunge: hand_m in [0.1, 0.6] m and 0 <= push_m < hand_m, got '
                             f'{self.hand_m}, {self.push_m}')


@dataclass(frozen=True)
class Valve:
    """Between two plunges, at the holding pose: the object spun about its own axis by
    ``spin_deg`` over ``spin_s``, held ``hold_s``, and spun back (see the module docstring)."""

    spin_deg: float = 52.0
    spin_s: float = 1.5
    hold_s: float = 1.0

    def __post_init__(self) -> None:
        _check_numbers(self, 'valve')


@dataclass(frozen=True)
class Winding:
    """The manoeuvre for one or two windings: the plunge, then the valve and the second
    plunge."""

    first: Plunge = Plunge()
    valve: Valve = Valve()
    second: Plunge = Plunge(hand_m=0.28, roll_deg=175.0, roll2_deg=-75.0, roll_at_deg=250.0)


@dataclass(frozen=True)
class PlungeByHand:
    """The first plunge's settings as lines in the hand distance H of its home (issue 29):
    each of ``FITTED`` a least-squares line through ``finds``, pairs (home H in m, {setting:
    value}) of plunges found winding once from a home at H; the other settings are the
    plunge's own. :meth:`at` holds for H within the finds' span (measured: outside it the
    lines do not wind, docs/physics_world.md); ``extrapolate=True`` for a study of the ends."""

    finds: tuple = ()
    #: the plunge YAML's section the finds come from (for messages)
    section: str = 'by_hand'

    #: the settings the searches varied, fitted to lines in H
    FITTED = ('roll_deg', 'roll_at_deg', 'push_m', 'roll2_deg', 'lean_deg', 'hand_m')

    def __post_init__(self) -> None:
        homes = [h for h, _ in self.finds]
        if len(set(homes)) < 2:
            raise ValueError(f'{self.section}: finds at two hand distances or more, got '
                             f'{homes}')
        for h, values in self.finds:
            if set(values) != set(self.FITTED) or not all(
                    math.isfinite(v) for v in (h, *values.values())):
                raise ValueError(f'{self.section}: the find at {h} m needs finite '
                                 f'{", ".join(self.FITTED)}, got {sorted(values)}')

    @classmethod
    def from_columns(cls, columns: dict, section: str = 'by_hand') -> 'PlungeByHand':
        """From a table of equal-length lists: ``home_m`` and each of ``FITTED``."""
        names = ('home_m', *cls.FITTED)
        if set(columns) != set(names):
            raise ValueError(f'{section}: columns {", ".join(names)}, got {sorted(columns)}')
        lengths = {len(columns[n]) if isinstance(columns[n], list) else -1 for n in names}
        if len(lengths) != 1 or -1 in lengths:
            raise ValueError(f'{section}: every column a list of the same length')
        try:
            rows = [(float(h), {n: float(columns[n][i]) for n in cls.FITTED})
                    for i, h in enumerate(columns['home_m'])]
        except (TypeError, ValueError):
            raise ValueError(f'{section}: every entry a number') from None
        return cls(tuple(rows), section)

    @property
    def span_m(self) -> tuple[float, float]:
        homes = [h for h, _ in self.finds]
        return min(homes), max(homes)

    def lines(self) -> dict[str, np.ndarray]:
        """Per setting, (slope per m, value at H = 0)."""
        homes = np.array([h for h, _ in self.finds])
        return {n: np.polyfit(homes, [v[n] for _, v in self.finds], 1) for n in self.FITTED}

    def at(self, hand_m: float, plunge: Plunge = Plunge(), extrapolate: bool = False
           ) -> Plunge:
        """``plunge`` with the fitted settings at ``hand_m``; ValueError outside the finds'
        span unless ``extrapolate``."""
        lo, hi = self.span_m
        if not extrapolate and not lo - 1e-9 <= hand_m <= hi + 1e-9:
            raise ValueError(f'{self.section}: hand distance {hand_m} m outside the finds\' span '
                             f'[{lo}, {hi}] m')
        return dataclasses.replace(plunge, **self.settings_at(hand_m))

    def settings_at(self, hand_m: float) -> dict[str, float]:
        """The fitted settings at ``hand_m`` (no check of the span)."""
        return {n: float(np.polyval(c, hand_m)) for n, c in self.lines().items()}


@dataclass(frozen=True)
class WindingByHand:
    """The manoeuvre at the hand distance asked (issue 29): from a home at H, the first plunge
    on its lines in H (``by_hand:``), and for two windings the valve and the second plunge on
    its own lines (``by_hand_second:``), the wrist roll held below ``w2_cap_rad`` and every
    path retimed so that no joint accelerates faster than ``accel_limit_rad_s2`` over 50 ms
    (:func:`~.moves.retime`). The plunges' other settings are ``plunge:``'s."""

    first: PlungeByHand
    valve: Valve
    second: PlungeByHand
    w2_cap_rad: float
    accel_limit_rad_s2: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.w2_cap_rad) and math.isfinite(self.accel_limit_rad_s2)
                and self.accel_limit_rad_s2 > 0):
            raise ValueError(f'winding by hand: a finite wrist-roll cap and a positive '
                             f'acceleration limit, got {self.w2_cap_rad}, '
                             f'{self.accel_limit_rad_s2}')

    def span_m(self, turns: int) -> tuple[float, float]:
        """The hand distances (m) the lines hold for ``turns`` windings."""
        if turns not in (1, 2):
            raise ValueError(f'winding by hand: turns 1 or 2, got {turns!r}')
        if turns == 1:
            return self.first.span_m
        (a, b), (c, d) = self.first.span_m, self.second.span_m
        return max(a, c), min(b, d)

    def _check_span(self, hand_m: float, turns: int, extrapolate: bool) -> None:
        lo, hi = self.span_m(turns)
        if not extrapolate and not lo - 1e-9 <= hand_m <= hi + 1e-9:
            raise ValueError(f'winding by hand: {hand_m} m outside [{lo}, {hi}] m for '
                             f'{turns} winding(s)')

    def steps(self, hand_m: float, turns: int, extrapolate: bool = False) -> list:
        """The manoeuvre's steps at ``hand_m`` for ``turns``: ['plunge', {settings}] and
        ['valve', {settings}] as :class:`~.search.Sequence` runs them from the home at H;
        ValueError outside :meth:`span_m` unless ``extrapolate``."""
        self._check_span(hand_m, turns, extrapolate)
        steps = [['plunge', self.first.settings_at(hand_m)]]
        if turns == 2:
            steps += [['valve', dataclasses.asdict(self.valve)],
                      ['plunge', self.second.settings_at(hand_m)]]
        return steps

    def winding_at(self, hand_m: float, base: Plunge = Plunge(), turns: int = 2,
                   extrapolate: bool = False) -> Winding:
        """The :class:`Winding` at ``hand_m`` (both plunges on their lines over ``base``, the
        valve): what :func:`winding_path` runs from the home at H for ``turns`` windings (its
        span checked; with one, the second plunge is there but not run)."""
        self._check_span(hand_m, turns, extrapolate)
        return Winding(dataclasses.replace(base, **self.first.settings_at(hand_m)), self.valve,
                       dataclasses.replace(base, **self.second.settings_at(hand_m)))

    def case(self, hand_m: float, turns: int, res: str, extrapolate: bool = False) -> dict:
        """A case of ``bench/studies/physics_sequences.py`` at band resolution ``res``."""
        return {'res': res, 'home_m': float(hand_m), 'w2cap': self.w2_cap_rad,
                'accel_limit': self.accel_limit_rad_s2,
                'steps': self.steps(hand_m, turns, extrapolate)}


def rotation_about(axis, angle: float) -> np.ndarray:
    """The rotation (3, 3) by ``angle`` rad about ``axis`` (3,)."""
    axis = np.asarray(axis, dtype=float)
    return pin.exp3(axis / np.linalg.norm(axis) * angle)


def _turn(a, b) -> np.ndarray:
    """The shortest rotation (3, 3) taking direction a onto direction b."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    return np.eye(3) if s < 1e-12 else rotation_about(axis, math.atan2(s, c))


def rotation_part(r: np.ndarray, fraction: float) -> np.ndarray:
    """The rotation r taken ``fraction`` of the way (about the same axis)."""
    return pin.exp3(fraction * pin.log3(r))


def min_jerk_steps(n: int) -> np.ndarray:
    """n minimum-jerk steps to 1."""
    return min_jerk(np.arange(1, n + 1) / n)


def plunge_poses(plunges, right_pose: np.ndarray, peg: np.ndarray, peg_axis: np.ndarray,
                 geom: SceneGeometry, home: np.ndarray | None = None
                 ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Gripper (position (3,), rotation (3, 3)) every 1 / RATE_HZ s of the plunges
    ``plunges`` (one :class:`Plunge`, or one per pass) in a row, each from where the last
    left the object, from the gripper pose ``right_pose`` (4, 4), for the tool's peg (or the
    fork's middle) at ``peg`` (3,) with its axis ``peg_axis`` (3,), base frame.

    With ``home`` (4, 4), the gripper first goes there (``settle_s``) and waits
    (``settle_hold_s``), and the plunges start and end there: the band then begins each
    plunge in the same state wherever the arm started (measured: from start poses 15 to 21 mm
    off it did not wind without this, docs/physics_world.md)."""
    plunges = [plunges] if isinstance(plunges, Plunge) else list(plunges)
    mount = object_mount(geom)
    poses: list[tuple[np.ndarray, np.ndarray]] = []
    if home is not None:
        first = plunges[0]
        r0, p0 = right_pose[:3, :3], right_pose[:3, 3]
        to_home = home[:3, :3] @ r0.T
        for a in min_jerk_steps(max(int(round(first.settle_s * RATE_HZ)), 1)):
            poses.append((p0 + a * (home[:3, 3] - p0), rotation_part(to_home, a) @ r0))
        poses += [poses[-1]] * int(round(first.settle_hold_s * RATE_HZ))
        right_pose = home
    start_p, start_r = right_pose[:3, 3].copy(), right_pose[:3, :3].copy()
    u0 = (start_r @ mount)[:, 2]

    def phase(seconds, fn):
        for a in min_jerk_steps(max(int(round(seconds * RATE_HZ)), 1)):
            poses.append(fn(a))
        return poses[-1]

    def rolled(r, deg, a):
        return rotation_about((r @ mount)[:, 2], math.radians(deg) * a) @ r

    r_pass = start_r
    for k, p in enumerate(plunges):
        above = peg + np.array([0.0, 0.0, p.hand_m])
        down = (peg - above) / np.linalg.norm(peg - above)
        spread = np.cross(peg_axis, -down)
        spread /= np.linalg.norm(spread)
        lean = math.radians(p.lean_deg)
        want = math.cos(lean) * down + math.sin(lean) * spread
        # pointing down: the object's z along ``want``, its x ``roll_at_deg`` about it from
        # the fork's spread direction, whatever the pose it comes from
        x_ref = spread - np.dot(spread, want) * want
        x_obj = rotation_about(want, math.radians(p.roll_at_deg)) @ (x_ref / np.linalg.norm(x_ref))
        point_obj = np.column_stack([x_obj, np.cross(want, x_obj), want])
        point_r = point_obj @ mount.T
        r_from = r_pass
        turn = point_r @ r_from.T
        phase(p.enter_s, lambda a: (start_p + a * (above - start_p),
                                    rotation_part(turn, a) @ r_from))
        p1, r1 = phase(p.roll_s, lambda a: (above, rolled(point_r, p.roll_deg, a)))
        low = above + p.push_m * want
        phase(p.push_s, lambda a: (p1 + a * (low - p1), r1))
        p2, r2 = phase(p.roll2_s, lambda a: (low, rolled(r1, p.roll2_deg, a)))
        p3, r3 = phase(p.push_s, lambda a: (p2 + a * (above - p2), r2))
        back = _turn((r3 @ mount)[:, 2], u0)
        phase(p.leave_s, lambda a: (p3 + a * (start_p - p3), rotation_part(back, a) @ r3))
        r_pass = poses[-1][1]
        hold = p.hold_s if k == len(plunges) - 1 else 0.5
        poses += [poses[-1]] * int(round(hold * RATE_HZ))
    return poses


def valve_poses(valve: Valve, right_pose: np.ndarray, geom: SceneGeometry
                ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Gripper (position (3,), rotation (3, 3)) every 1 / RATE_HZ s of the valve from the
    gripper pose ``right_pose`` (4, 4): spun about the object's axis, held, spun back."""
    p0, r0 = right_pose[:3, 3].copy(), right_pose[:3, :3].copy()
    axis = (r0 @ object_mount(geom))[:, 2]
    spin = [(p0, rotation_about(axis, math.radians(valve.spin_deg) * a) @ r0)
            for a in min_jerk_steps(max(int(round(valve.spin_s * RATE_HZ)), 1))]
    return spin + [spin[-1]] * int(round(valve.hold_s * RATE_HZ)) + spin[::-1]


def winding_poses(winding: Winding, turns: int, right_pose: np.ndarray, peg: np.ndarray,
                  peg_axis: np.ndarray, geom: SceneGeometry, home: np.ndarray | None = None
                  ) -> tuple[list, int]:
    """Gripper poses of the manoeuvre for ``turns`` (1 or 2) windings (as
    :func:`plunge_poses`), and how many of them come before the second plunge."""
    if turns not in (1, 2):
        raise ValueError(f'winding: turns 1 or 2, got {turns!r}')
    poses = plunge_poses(winding.first, right_pose, peg, peg_axis, geom, home)
    if turns == 1:
        return poses, len(poses)
    end = np.eye(4)
    end[:3, 3], end[:3, :3] = poses[-1]
    poses += valve_poses(winding.valve, end, geom)
    n_before = len(poses)
    return poses + plunge_poses(winding.second, end, peg, peg_axis, geom, home), n_before


def _frames(kin: BaxterKinematics, q0, left_q, peg_offset_m: float, peg_axis_local, home_q):
    """The right gripper's pose (4, 4) at ``q0``, the tool's peg (3,) and axis (3,), and the
    gripper pose at ``home_q`` (None without it), base frame."""
    from ..core.band.physics import tool_peg
    right, left_pose = kin.gripper_poses(q0, left_q)
    peg, axis = tool_peg(left_pose, peg_offset_m, peg_axis_local)
    home = None if home_q is None else kin.gripper_poses(home_q, left_q)[0]
    return right, peg, axis, home


def capped_wrist(path: np.ndarray, cap_rad: float, smooth: int = 11) -> np.ndarray:
    """The joint path (N, 7) with the wrist roll (w2) held below ``cap_rad``, the cap's
    corners smoothed by a running mean over ``smooth`` samples (110 ms at 100 Hz): the second
    plunge's way up away from the w2 stop instead of at the IK's clamp (issue 29)."""
    capped = np.minimum(path[:, 6], cap_rad)
    half = smooth // 2
    padded = np.concatenate([np.full(half, capped[0]), capped, np.full(half, capped[-1])])
    out = np.array(path, dtype=float)
    out[:, 6] = np.convolve(padded, np.ones(smooth) / smooth, 'valid')
    return out


#: the wrist roll (w2) this close to its URDF limit is at its stop
WRIST_STOP_RAD = 0.06


def winding_path(kin: BaxterKinematics, q0: np.ndarray, left_q: np.ndarray,
                 geom: SceneGeometry, peg_offset_m: float, peg_axis_local,
                 winding: Winding = Winding(), turns: int = 1, home_q=None,
                 speed_margin: float = SPEED_MARGIN, w2_cap_rad: float | None = None,
                 accel_limit: float | None = None) -> tuple:
    """:func:`plunge_path` for :func:`winding_poses`: times (N,) s, right-arm joints (N, 7),
    the worst IK error (m, rad) and the worst IK error (m, rad) where the wrist roll is at
    its stop (within WRIST_STOP_RAD of its limit; the second plunge's way up, by design).
    With ``w2_cap_rad`` the wrist roll is held below it (:func:`capped_wrist`; the IK errors
    are the IK's, before the cap), with ``accel_limit`` (rad/s^2) the path as run is retimed
    to it (:func:`~.moves.retime`): the manoeuvre at H (:class:`WindingByHand`)."""
    right, peg, axis, home = _frames(kin, q0, left_q, peg_offset_m, peg_axis_local, home_q)
    poses, _ = winding_poses(winding, turns, right, peg, axis, geom, home)
    times, path, _ = ik_path(kin, q0, poses, rate_hz=RATE_HZ, speed_margin=speed_margin)
    errors = ik_errors(kin, path, poses, left_q)
    if w2_cap_rad is not None:
        path = capped_wrist(path, w2_cap_rad)
    if accel_limit is not None:
        times = retime(path, kin.arm_limits('right').velocity, RATE_HZ, speed_margin,
                       accel_limit)
    return (times, path) + errors


def ik_errors(kin: BaxterKinematics, path: np.ndarray, poses: list, left_q) -> tuple:
    """The worst IK error (m, rad) of ``path`` (N + 1, 7; from :func:`ik_path`) against its
    ``poses`` (N), and apart from it the worst where the wrist roll is at its stop (within
    WRIST_STOP_RAD of its limit)."""
    lim = kin.arm_limits('right')
    worst, at_stop = [0.0, 0.0], [0.0, 0.0]
    for q, (position, rotation) in zip(path[1:], poses):
        got = kin.gripper_poses(q, left_q)[0]
        err = (float(np.linalg.norm(got[:3, 3] - position)),
               float(np.linalg.norm(pin.log3(rotation.T @ got[:3, :3]))))
        stop = min(q[6] - lim.lower[6], lim.upper[6] - q[6]) < WRIST_STOP_RAD
        into = at_stop if stop else worst
        into[0], into[1] = max(into[0], err[0]), max(into[1], err[1])
    return tuple(worst), tuple(at_stop)


def plunge_path(kin: BaxterKinematics, q0: np.ndarray, left_q: np.ndarray, geom: SceneGeometry,
                peg_offset_m: float, peg_axis_local, plunges=Plunge(), home_q=None,
                speed_margin: float = SPEED_MARGIN
                ) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Times (N,) s, right-arm joints (N, 7) from ``q0``, and the worst IK error (m, rad) of
    the plunges (one :class:`Plunge` or one per pass), the left arm at ``left_q``; the tool's
    peg ``peg_offset_m`` beyond the left gripper along its approach axis, its axis
    ``peg_axis_local`` in the left gripper frame; with ``home_q`` (7,), by way of that pose's
    gripper pose (:func:`plunge_poses`' ``home``); every step stretched until each joint
    is within ``speed_margin`` of its URDF speed limit."""
    right, peg, axis, home = _frames(kin, q0, left_q, peg_offset_m, peg_axis_local, home_q)
    return ik_path(kin, q0, plunge_poses(plunges, right, peg, axis, geom, home),
                   rate_hz=RATE_HZ, speed_margin=speed_margin)


def _load(path, scene_path) -> tuple:
    """The physics settings, the file's mapping and its :class:`Plunge` (see
    :func:`load_plunge`)."""
    from pathlib import Path

    from ..core.band.physics import load_physics
    from ..core.yaml_map import read_mapping, section
    path = Path(path)
    data = read_mapping(path, 'the plunge')
    physics = load_physics(scene_path, path)
    sections = {key: section(data, key, path) for key in ('plunge', 'valve', 'second')}
    try:
        return physics, sections, Plunge(**sections['plunge'])
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{path}: {exc}') from None


def load_winding(path, scene_path=None):
    """The physics settings and the :class:`Winding` of a plunge YAML: its ``plunge:``, its
    ``valve:``, and its ``second:`` (overrides of the plunge for the second pass);
    ValueError naming the file."""
    physics, data, first = _load(path, scene_path)
    try:
        return physics, Winding(first, Valve(**data['valve']),
                                dataclasses.replace(first, **data['second']))
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{path}: {exc}') from None


def _section(path, key: str) -> tuple:
    """(the path, the ``key:`` section of the plunge YAML there as a dict)."""
    from pathlib import Path

    from ..core.yaml_map import read_mapping, section
    path = Path(path)
    return path, section(read_mapping(path, 'the plunge'), key, path)


def load_plunge_by_hand(path) -> PlungeByHand:
    """The ``by_hand:`` table of a plunge YAML as a :class:`PlungeByHand`; ValueError naming
    the file."""
    path, data = _section(path, 'by_hand')
    try:
        return PlungeByHand.from_columns(data)
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from None


def load_winding_by_hand(path) -> WindingByHand:
    """The manoeuvre at the hand distance asked from a plunge YAML: ``by_hand:``,
    ``by_hand_second:``, the valve and wrist-roll cap of ``converged:`` and ``motion:``'s
    ``accel_limit_rad_s2``; ValueError naming the file."""
    first = load_plunge_by_hand(path)
    valve, _, cap = load_converged_second(path)
    path, second = _section(path, 'by_hand_second')
    _, motion = _section(path, 'motion')
    try:
        return WindingByHand(first, valve, PlungeByHand.from_columns(second, 'by_hand_second'),
                             cap, float(motion['accel_limit_rad_s2']))
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f'{path}: {exc}') from None


def load_converged_second(path) -> tuple[Valve, dict, float]:
    """The ``converged:`` section of a plunge YAML: the valve, the second plunge's overrides of
    ``plunge:``, and the wrist-roll cap (rad) they wind twice with at 80 nodes and finer
    (issue 29); ValueError naming the file."""
    path, data = _section(path, 'converged')
    try:
        valve = Valve(spin_deg=data.pop('spin_deg'))
        cap = float(data.pop('w2_cap_rad'))
        dataclasses.replace(Plunge(), **data)                    # the overrides are settings
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f'{path}: converged: {exc}') from None
    return valve, data, cap


def load_plunge(path, scene_path=None):
    """The physics settings (scene.yaml's, with the file's ``physics:`` overrides) and the
    :class:`Plunge` of a plunge YAML (``config/plunge.yaml``); ValueError naming the file."""
    physics, _, plunge = _load(path, scene_path)
    return physics, plunge
