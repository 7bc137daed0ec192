"""The physics teacher: demonstrations that wind the physics band once or twice, by the plunge.

The scripted teacher (:mod:`.teacher`) winds the kinematic world's band, which no physical
band follows (docs/physics_world.md). This one teaches in the physics world, with the one
motion found that winds a physical band (:mod:`.plunge`, ``config/plunge.yaml``). Each
demonstration, about 16 s (one winding) or 32 s (two) at 100 Hz (the Baxter's joint-state
rate):

1. starts where the teacher's hand happens to be: the plunge's home pose (object level, hand
   0.30 m above the tool) with every joint off by N(0, ``start_noise_rad``);
2. plunges, going home first, with every parameter of the plunge's search (timings, hand
   height, rolls, push, lean) off its value by N(0, ``param_noise``) of it: no two are alike;
   for two windings then the valve and the second plunge, each parameter off the same way;
3. moves to the demonstration's hand distance through the holding family (the object level)
   at a speed drawn for it, and holds.

By hand (:func:`generate` with a :class:`~.plunge.WindingByHand`, issue 29): the home is at the
demonstration's own hand distance H, drawn first, and the manoeuvre is the one at H (both
plunges' settings on their lines in H, each then off by the same noise, the wrist roll capped,
the path retimed to the acceleration limit); after it the arm holds at H: there is no move to
another hand distance.

A teacher's seed draws all of that; the first half of a set winds once and the second half
twice (:func:`turns_of`), and within each half the hand distances are stratified over
``hand_range_m`` (each member anywhere in its part, not in the part's middle). The spread of
start and parameters is the one measured as what the plunge withstands (9 of 10 wind under
either, docs/physics_world.md), so a seed now and then fails: like a teacher, the set then
redoes that member with the next seed.

Every demonstration is run in the physics world exactly as mock_baxter will run it when its
bag is replayed (the same samples, band updates on the same :class:`~klwind_ros.core.band.
world.BandClock`), and screened on what the physics did: no slack, no contact loss, no
fall-off, no collision (the band sliding down to the collar, ``slip``, is the plunge's own
way), the GLI up by one or two windings (0.7 to 1.3 above the hooked band per winding less
one: 1.7 to 2.3 for two), joints within the URDF limits and speeds, and every pose reached
(the IK within 1 mm and 1 mrad) but where the wrist roll is at its stop by design (the second
plunge's way up, :mod:`.plunge`; within 3 mm there).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..core.band.physics import PhysicsSettings, PhysicsWorld, Start
from ..core.band.scene import SceneGeometry
from ..core.band.world import BandClock, advance
from ..core.robot.kinematics import BaxterKinematics
from .moves import hand_distance_path, holding_pose
from .plunge import Winding, WindingByHand, winding_path
from .stirring import Demonstration, quantise
from .teacher import redo_failed

RATE_HZ = 100.0
#: the plunge's parameters that a teacher varies (those its search varied)
VARIED = ('hand_m', 'roll_deg', 'roll_s', 'push_m', 'push_s', 'roll2_deg', 'roll2_s',
          'enter_s', 'leave_s', 'lean_deg', 'roll_at_deg')
#: the valve's parameters that a teacher varies
VALVE_VARIED = ('spin_deg', 'spin_s')
#: the IK's position error allowed where the wrist roll is at its stop (m)
STOP_POSITION_ERROR_M = 0.003
#: the compatibility events (the paper's constraint) that make a demonstration unusable
FORBIDDEN_EVENTS = ('slack', 'contact_loss', 'off_rod', 'collision')


@dataclass(frozen=True)
class PhysicsTeacherSetup:
    """What the physics teacher draws from, and its home."""

    home_hand_m: float = 0.30              # the plunge's home: object level this far above
    start_noise_rad: float = 0.01          # per joint, off the home pose
    param_noise: float = 0.02              # of each varied plunge parameter's value
    hand_range_m: tuple = (0.20, 0.46)     # final hand distances (the holding family holds)
    hand_speed_m_s: tuple = (0.04, 0.10)   # mean speed of the move to it
    hold_s: tuple = (1.5, 2.5)             # at the end
    speed_margin: float = 0.45             # of the URDF speed limits: under the planner's
                                           # velocity_scale 0.5, so that it can follow


def home_pose(kin: BaxterKinematics, left_q, seed_q, setup=PhysicsTeacherSetup()
              ) -> np.ndarray:
    """The plunge's home (7,): the holding pose at ``setup.home_hand_m``."""
    return holding_pose(kin, setup.home_hand_m, left_q, seed_q)


def turns_of(j: int, count: int) -> int:
    """How many windings member ``j`` of a set of ``count`` teaches: the first half (rounded
    up) once, the rest twice."""
    return 1 if j < (count + 1) // 2 else 2


def draw(seed: int, winding: Winding, hand_part: tuple, setup=PhysicsTeacherSetup()) -> dict:
    """What seed ``seed`` makes of the demonstration: start-pose noise (7,), the manoeuvre,
    the hand distance (in ``hand_part``), the speed there and the hold. The first plunge's
    draws come first, so that a member's first plunge does not depend on its turns."""
    rng = np.random.default_rng([seed, 16])
    noise = rng.normal(0.0, setup.start_noise_rad, 7)
    first = varied(winding.first, VARIED, rng, setup.param_noise)
    out = {'start_noise_rad': noise.tolist(), 'hand_m': float(rng.uniform(*hand_part)),
           'hand_speed_m_s': float(rng.uniform(*setup.hand_speed_m_s)),
           'hold_s': float(rng.uniform(*setup.hold_s))}
    out['winding'] = Winding(first, varied(winding.valve, VALVE_VARIED, rng, setup.param_noise),
                             varied(winding.second, VARIED, rng, setup.param_noise))
    return out


def varied(settings, names, rng: np.random.Generator, noise: float):
    """``settings`` (a frozen dataclass) with each field of ``names`` off its value by
    N(0, ``noise``) of it, drawn from ``rng`` in the order of ``names``."""
    return dataclasses.replace(settings, **{n: getattr(settings, n) *
                                            (1.0 + rng.normal(0.0, noise)) for n in names})


def physics_rollout(world, kin: BaxterKinematics, t_s: np.ndarray, right: np.ndarray,
                    left: np.ndarray, band_rate_hz: float = 100.0) -> tuple:
    """The world's band along a path as mock_baxter's replay runs it (band updates where
    :class:`BandClock` says, the bag's own times): indices (M,), GLI (M,), hand distance
    (M,), band polygons (M, n, 3), and the events as (index, event) pairs."""
    clock = BandClock(1.0 / band_rate_hz)
    idx, gli, hand, bands, events = [], [], [], [], []
    t_ns = np.round(np.asarray(t_s) * 1e9).astype(np.int64)
    for i, (t, q) in enumerate(zip(t_ns - t_ns[0], right)):
        if not clock.due(int(t)):
            continue
        s = advance(world, kin, q, left, int(t) * 1e-9)     # as the replay computes it
        idx.append(i)
        gli.append(s.gli)
        hand.append(s.hand_distance_m)
        bands.append(s.band)
        events += [(i, e) for e in s.events]
    return np.array(idx), np.array(gli), np.array(hand), np.array(bands), events


def draw_by_hand(seed: int, by_hand: WindingByHand, base: Winding, hand_part: tuple,
                 setup=PhysicsTeacherSetup(), turns: int = 2) -> dict:
    """:func:`draw` for the manoeuvre at H: the hand distance first, then the start-pose
    noise, the manoeuvre at H (``by_hand``'s lines over ``base.first``) with its varied
    settings off as :func:`draw` draws them, and the hold."""
    rng = np.random.default_rng([seed, 29])
    hand_m = float(rng.uniform(*hand_part))
    noise = rng.normal(0.0, setup.start_noise_rad, 7)
    at = by_hand.winding_at(hand_m, base.first, turns)
    first = varied(at.first, VARIED, rng, setup.param_noise)
    out = {'start_noise_rad': noise.tolist(), 'hand_m': hand_m,
           'hold_s': float(rng.uniform(*setup.hold_s))}
    out['winding'] = Winding(first, varied(at.valve, VALVE_VARIED, rng, setup.param_noise),
                             varied(at.second, VARIED, rng, setup.param_noise))
    return out


def generate(seed: int, geom: SceneGeometry, physics: PhysicsSettings, winding: Winding,
             kin: BaxterKinematics, left: np.ndarray, home: np.ndarray, hand_part: tuple,
             setup: PhysicsTeacherSetup = PhysicsTeacherSetup(), turns: int = 1,
             band_start: Start | str = Start.HOOKED, by_hand: WindingByHand | None = None
             ) -> Demonstration:
    """One demonstration from ``seed`` winding ``turns`` times (see the module docstring),
    its physics band along it (GLI and hand distance at every sample, from the band updates
    between); the band starts as ``band_start`` (hooked for every demonstration; wound once for
    the convergence study's question whether a plunge adds a winding to a wound band). With
    ``by_hand``, the manoeuvre at the demonstration's own hand distance from a home there
    (``home`` seeds its IK), ``winding`` the plunge's other settings."""
    cap = accel = None
    if by_hand is not None:
        p = draw_by_hand(seed, by_hand, winding, hand_part, setup, turns)
        home = holding_pose(kin, p['hand_m'], left, home)
        cap, accel = by_hand.w2_cap_rad, by_hand.accel_limit_rad_s2
    else:
        p = draw(seed, winding, hand_part, setup)
    start = home + np.asarray(p['start_noise_rad'])
    times, path, worst, at_stop = winding_path(kin, start, left, geom, physics.peg_offset_m,
                                               physics.peg_axis, p['winding'], turns,
                                               home_q=home, speed_margin=setup.speed_margin,
                                               w2_cap_rad=cap, accel_limit=accel)
    if by_hand is not None:                 # a hold at H: the winding was there
        hold = np.repeat(path[-1:], int(round(p['hold_s'] * RATE_HZ)), axis=0)
        times = np.concatenate([times, times[-1] + (1 + np.arange(len(hold))) / RATE_HZ])
        path = np.vstack([path, hold])
    else:                                   # then to the demonstration's hand distance
        reach = abs(p['hand_m'] - setup.home_hand_m)
        leg_s = max(1.875 * reach / p['hand_speed_m_s'], 0.5)
        move_t, move = hand_distance_path(kin, (setup.home_hand_m, p['hand_m']), left,
                                          path[-1], seconds_per_leg=leg_s, rate_hz=RATE_HZ,
                                          hold_s=p['hold_s'])
        times = np.concatenate([times, times[-1] + 1.0 / RATE_HZ + move_t])
        path = np.vstack([path, move])
    # one sample every 10 ms (the plunge's steps stretch where a joint would be too fast)
    t = np.arange(int(np.floor(times[-1] * RATE_HZ)) + 1) / RATE_HZ
    right = np.column_stack([np.interp(t, times, path[:, j]) for j in range(7)])
    right = quantise(right)
    velocity = quantise(np.gradient(right, t, axis=0))
    idx, gli, hand, bands, events = physics_rollout(PhysicsWorld(geom, physics, band_start), kin, t,
                                                    right, left)
    used = p['winding'] if turns == 2 else dataclasses.replace(
        p['winding'], valve=None, second=None)
    params = {'turns': turns, 'start_noise_rad': p['start_noise_rad'],
              'winding': dataclasses.asdict(used), 'hand_m': p['hand_m'],
              'hand_speed_m_s': p.get('hand_speed_m_s'), 'hold_s': p['hold_s'],
              'ik_worst_error': max(worst), 'ik_stop_error_m': at_stop[0]}
    if by_hand is not None:
        params.update(by_hand=True, w2_cap_rad=by_hand.w2_cap_rad,
                      accel_limit_rad_s2=by_hand.accel_limit_rad_s2)
    return Demonstration(seed, t, right, velocity, np.asarray(left, dtype=float), None,
                         np.interp(t, t[idx], gli), np.interp(t, t[idx], hand), events, params,
                         idx, bands)


def check(demo: Demonstration, kin: BaxterKinematics) -> list[str]:
    """What makes a physics demonstration unusable (empty if none)."""
    problems = []
    lim = kin.arm_limits('right')
    if not np.all(lim.contains(demo.right)):
        problems.append('joint outside the URDF limits')
    if np.any(np.abs(demo.right_velocity).max(axis=0) > lim.velocity):
        problems.append('faster than the URDF velocity limit')
    bad = [(i, e) for i, e in demo.events if e in FORBIDDEN_EVENTS]
    if bad:
        i, e = bad[0]
        problems.append(f'{len(bad)} compatibility events, first {e} at {demo.t_s[i]:.2f} s')
    rise = float(np.median(demo.gli[-20:]) - np.median(demo.gli[:20]))
    turns = demo.params.get('turns', 1)
    if not turns - 0.3 < rise < turns + 0.3:
        problems.append(f'GLI {demo.gli[0]:.2f} -> {demo.gli[-1]:.2f}: not '
                        f'{"one winding" if turns == 1 else f"{turns} windings"}')
    if demo.params['ik_worst_error'] > 1e-3:
        problems.append(f'IK error {demo.params["ik_worst_error"]:.1e}')
    if demo.params.get('ik_stop_error_m', 0.0) > STOP_POSITION_ERROR_M:
        problems.append(f'IK error at the wrist stop {demo.params["ik_stop_error_m"]:.1e} m')
    return problems


def hand_part(j: int, count: int, setup=PhysicsTeacherSetup()) -> tuple[float, float]:
    """Member ``j``'s part of ``setup.hand_range_m``: the range cut into as many equal parts
    as members winding as often as it does (:func:`turns_of`), its own by rank among them."""
    same = [k for k in range(count) if turns_of(k, count) == turns_of(j, count)]
    edges = np.linspace(*setup.hand_range_m, len(same) + 1)
    r = same.index(j)
    return float(edges[r]), float(edges[r + 1])


def generate_set(count: int, geom: SceneGeometry, physics: PhysicsSettings, winding: Winding,
                 left, seed_q, base_seed: int = 0, setup=PhysicsTeacherSetup(),
                 max_tries: int = 50, progress=None, indices=None,
                 by_hand: WindingByHand | None = None) -> list[Demonstration]:
    """``count`` demonstrations that pass :func:`check`, member j winding
    :func:`turns_of` times, its hand distance in :func:`hand_part`; seeds from
    ``base_seed``, a failed seed redone with the next (the set is deterministic).
    ``indices`` (default all): only those members, the first from ``base_seed``. With
    ``by_hand`` the manoeuvre at each member's hand distance (:func:`generate`), the hand
    distances over the span its lines hold for the member's windings."""
    kin = BaxterKinematics()
    left = np.asarray(left, dtype=float)
    home = home_pose(kin, left, np.asarray(seed_q, dtype=float), setup)
    todo = list(range(count) if indices is None else indices)
    if any(not 0 <= j < count for j in todo):
        raise ValueError(f'indices {todo} are not all in [0, {count})')

    def attempt(seed, j):
        turns = turns_of(j, count)
        mine = setup if by_hand is None else dataclasses.replace(
            setup, hand_range_m=by_hand.span_m(turns))
        demo = generate(seed, geom, physics, winding, kin, left, home,
                        hand_part(j, count, mine), mine, turns, by_hand=by_hand)
        return demo, check(demo, kin)
    return redo_failed(todo, attempt, base_seed, max_tries, progress)
