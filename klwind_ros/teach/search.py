"""What the manoeuvre searches share (``bench/studies/physics_*.py``): the motion families'
parameters, a rollout's score, the band-round-the-arm check, the plunge's scene, running a
joint path in a band world, and the cross-entropy method.

A search draws parameters in [-1, 1] (:func:`values_of` maps them to a family's ranges), runs
the motion in the physics world, and scores it by :func:`score_of`: the band's GLI with the
object at the end, less penalties for the events, and 0 if the band went round the arm
(:func:`around_arm`). Hooked, the GLI is about 0.87 to 0.93; one winding about 1.85, two about
2.9. The plunge found this way is :mod:`.plunge` (``docs/physics_world.md``).
:func:`run_sequence` runs plunges and valves in a row on a variant of the object at any band
resolution (the convergence studies).
"""
from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from ..core.band.gli import gli
from ..core.band.physics import PhysicsDiverged, PhysicsWorld, Resolution, tool_peg
from ..core.band.scene import load_scene
from ..core.band.world import advance
from ..core.robot.kinematics import BaxterKinematics
from ..files import config_path, load_poses
from . import plunge as pl
from . import plunge_teacher as pt
from .moves import holding_pose, ik_path, peak_acceleration, retime
from .plunge import RATE_HZ, load_plunge, load_winding, plunge_poses

#: the physics teacher's share of the URDF speed limits (teach/plunge_teacher.py)
SPEED_MARGIN = 0.45
#: band nodes this near the object's axis count as on it (:func:`where_along`), m
NEAR_AXIS_M = 0.03


#: the pose family: (name, low, high) of each parameter, in degrees, seconds and metres
POSE_PARAMS = (('twist_deg', -200.0, 200.0), ('twist_s', 0.5, 2.0),
               ('twist_pivot_m', -0.25, 0.16),
               ('flip_deg', -200.0, 200.0), ('flip_s', 0.5, 2.0), ('flip_pivot_m', -0.25, 0.16),
               ('flip_dz_m', -0.12, 0.05),
               ('spin_deg', -200.0, 200.0), ('spin_s', 0.5, 2.0), ('spin_pivot_m', -0.25, 0.16),
               ('back_s', 0.5, 2.0))


#: the stir family: the object pointed down the band line at the tool and stirred round a
#: cone whose axis leans toward one of the fork's pegs, so that (in the object's frame) one
#: strand goes round it and the other does not
STIR_PARAMS = (('tilt_deg', 3.0, 45.0), ('lean_deg', -30.0, 30.0), ('phase_deg', -180.0, 180.0),
               ('turn_deg', -540.0, 540.0), ('turn_s', 1.0, 4.0), ('hand_m', 0.18, 0.34),
               ('enter_s', 0.8, 2.5), ('leave_s', 0.8, 2.5))


#: the plunge family: the object pointed down the band line at the tool (the band slides to
#: the collar), rolled about its own axis (the strands cross between collar and tool), pushed
#: down so its head goes through the crossing, rolled again, and brought back up and level
PLUNGE_PARAMS = (('hand_m', 0.20, 0.42), ('roll_deg', -270.0, 270.0), ('roll_s', 0.5, 2.5),
                 ('push_m', 0.0, 0.20), ('push_s', 0.5, 2.5), ('roll2_deg', -270.0, 270.0),
                 ('roll2_s', 0.5, 2.5), ('enter_s', 0.8, 2.5), ('leave_s', 0.8, 2.5),
                 ('lean_deg', -40.0, 40.0), ('roll_at_deg', -33.0, 327.0))


def family_params(family: str):
    """(name, low, high) of each parameter of a family: pose, stir, plunge or second (the
    second plunge's are the plunge's)."""
    return {'pose': POSE_PARAMS, 'stir': STIR_PARAMS, 'plunge': PLUNGE_PARAMS,
            'second': PLUNGE_PARAMS}[family]


def values_of(family: str, params) -> dict:
    """The family's parameters by name, from ``params`` in [-1, 1] (clipped there)."""
    p = np.clip(np.asarray(params, dtype=float), -1.0, 1.0)
    return {name: lo + (x + 1.0) * 0.5 * (hi - lo) for (name, lo, hi), x in
            zip(family_params(family), p)}


#: the right arm from the gripper to the shoulder mount (URDF frames)
ARM_CHAIN = ('right_gripper', 'right_hand_link', 'right_wrist', 'right_lower_forearm',
             'right_lower_elbow', 'right_upper_shoulder', 'right_arm_mount')


def score_of(end_gli: float, events: list, illegal: bool, ik_error) -> float:
    """A rollout's score (the module docstring): its end GLI, 0 if the band went round the
    arm (``illegal``), less the penalties for its events; appends 'ik_miss' to ``events``
    when the IK error (m, rad) is beyond 5 mm or 0.05 rad."""
    score = 0.0 if illegal else end_gli
    score -= 1.0 if 'collision' in events else 0.0
    score -= 0.5 if {'contact_loss', 'off_rod', 'diverged'} & set(events) else 0.0
    if ik_error[0] > 0.005 or ik_error[1] > 0.05:
        # graded, so that the search can climb back into the arm's reach
        events.append('ik_miss')
        score -= min(2.0, 1.0 + ik_error[0] / 0.05 + ik_error[1] / 0.5)
    return score


def around_arm(kin, q, left, band) -> float:
    """The band's GLI with the right arm's chain (gripper, wrist, forearm, elbow, shoulder,
    down to the floor): leaving 0 means the band went round the arm, over the held end, which
    winds the robot, not the object."""
    chain = np.array([f[:3, 3] for f in kin.frame_poses(ARM_CHAIN, right=q, left=left)])
    chain = np.vstack([chain, chain[-1] - [0.0, 0.0, 2.0]])
    return gli(band, chain, closed_a=True)


class Scene:
    """Kinematics, the holding (home) pose, the tool's peg, the plunge's physics and plunge."""

    def __init__(self) -> None:
        self.kin = BaxterKinematics()
        poses = load_poses()
        self.left = np.array(poses['left_hold'])
        self.q0 = holding_pose(self.kin, 0.30, self.left, np.array(poses['start_right']))
        self.geom = load_scene(config_path('scene.yaml'))
        self.physics, self.plunge = load_plunge(config_path('plunge.yaml'),
                                                config_path('scene.yaml'))
        self.home, left_pose = self.kin.gripper_poses(self.q0, self.left)
        self.peg, self.axis = tool_peg(left_pose, self.physics.peg_offset_m,
                                       self.physics.peg_axis)

    def path(self, poses, q_from=None):
        return ik_path(self.kin, self.q0 if q_from is None else q_from, poses,
                       rate_hz=RATE_HZ, speed_margin=SPEED_MARGIN)

    def plunges(self, plunges, from_pose=None):
        """Gripper poses of plunges in a row from ``from_pose`` (default: home) by way of
        home."""
        return plunge_poses(plunges, self.home if from_pose is None else from_pose, self.peg,
                            self.axis, self.geom, self.home)


def where_along(state) -> dict[int, int]:
    """Band nodes within NEAR_AXIS_M of the object's axis, per whole cm from its held end."""
    u = state.rod[-1] - state.rod[0]
    u = u / np.linalg.norm(u)
    d = state.band - state.rod[0]
    a = d @ u
    near = np.linalg.norm(d - a[:, None] * u, axis=1) < NEAR_AXIS_M
    cm, counts = np.unique(np.floor(a[near] * 100).astype(int), return_counts=True)
    return dict(zip(cm.tolist(), counts.tolist()))


def run_path(scene, world, times, path, t0=0.0, check_arm=True):
    """Run the joints ``path`` at ``times`` (+ ``t0``) in ``world``: (GLI per step, events,
    largest band-arm GLI, (first state, last state))."""
    glis, events, arm, state, first = [], [], 0.0, None, None
    try:
        for k, (t, q) in enumerate(zip(times, path)):
            state = advance(world, scene.kin, q, scene.left, t0 + t)
            first = state if first is None else first
            glis.append(state.gli)
            events += state.events
            if check_arm and k % 10 == 0:
                arm = max(arm, abs(around_arm(scene.kin, q, scene.left, state.band)))
    except PhysicsDiverged:
        events.append('diverged')
    return np.array(glis), events, arm, (first, state)


#: the cross-entropy method's elite (rollouts refitted to) and the old Gaussian's share
CEM_ELITE, CEM_KEEP = 4, 0.3


def cem_refit(pop: np.ndarray, scores, mean: np.ndarray, std: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """The cross-entropy method's update: the Gaussian refitted to the ``CEM_ELITE`` best
    rows of ``pop`` (n, d) by ``scores`` (n,, higher is better), smoothed with the old
    ``mean`` and ``std`` by ``CEM_KEEP``."""
    order = np.argsort(-np.asarray(scores, dtype=float), kind='stable')[:CEM_ELITE]
    return ((1 - CEM_KEEP) * pop[order].mean(axis=0) + CEM_KEEP * mean,
            (1 - CEM_KEEP) * pop[order].std(axis=0) + CEM_KEEP * std)


def logged(log, line: dict, best: dict | None) -> dict:
    """``line`` written to the open JSON-lines ``log`` (flushed: a search may be stopped);
    the better by ``score`` of it and ``best``."""
    log.write(json.dumps(line) + '\n')
    log.flush()
    return line if best is None or line['score'] > best['score'] else best


def cem(rollout, mean, std0: float, out: Path, seed: int, iterations: int,
        population: int) -> int:
    """The cross-entropy method from ``mean`` (parameters in [-1, 1]): ``population``
    rollouts an iteration (``rollout(x)`` returns a dict with ``score``, ``gli_end`` and
    ``events``), the best 4 refit the Gaussian (smoothed 0.7 / 0.3); every rollout logged to
    ``out/rollouts.jsonl``, the best to ``out/best.json``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    std = np.full(len(mean), std0)
    best = None
    t_start = time.monotonic()
    with (out / 'rollouts.jsonl').open('a') as log:
        for it in range(iterations):
            pop = np.clip(mean + std * rng.standard_normal((population, len(mean))), -1, 1)
            results = []
            for x in pop:
                r = {'iteration': it, **rollout(x), 'params': x.tolist()}
                best = logged(log, r, best)
                results.append(r)
            scores = [r['score'] for r in results]
            mean, std = cem_refit(pop, scores, mean, std)
            top = results[int(np.argmax(scores))]
            print(f'iteration {it + 1}/{iterations}: best {top["score"]:.3f} '
                  f'(GLI {top["gli_end"]:.3f}), overall {best["score"]:.3f}, '
                  f'{time.monotonic() - t_start:.0f} s', flush=True)
    (out / 'best.json').write_text(json.dumps(best, indent=1))
    print(f'best: score {best["score"]}, GLI {best["gli_end"]}, events {best["events"]}; '
          f'{out / "rollouts.jsonl"}')
    return 0


#: what :func:`sequence_setup` loads, once a process
_SEQUENCE_SETUP: dict = {}


def sequence_setup() -> dict:
    """Kinematics, config/plunge.yaml's physics and manoeuvre, the left arm, the home."""
    if not _SEQUENCE_SETUP:
        kin = BaxterKinematics()
        physics, winding = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
        left = np.asarray(load_poses()['left_hold'], dtype=float)
        home = pt.home_pose(kin, left, np.asarray(load_poses()['start_right'], dtype=float))
        _SEQUENCE_SETUP.update(kin=kin, physics=physics, winding=winding, left=left,
                               home=home, geom=load_scene(config_path('scene.yaml')))
    return _SEQUENCE_SETUP


def where_text(state) -> str:
    """:func:`where_along` as text, 'cm:nodes ...'."""
    return ' '.join(f'{k}:{v}' for k, v in where_along(state).items())


def _sequence_world(case: dict, physics):
    twist = case.get('part_twist_deg')
    if twist is None:
        return PhysicsWorld(sequence_setup()['geom'], physics, case.get('start', 'hooked'))

    class Turned(PhysicsWorld):
        """The object's boxes turned about its axis (the object held turned)."""

        def _xml(self, points, spread_local):
            xml = super()._xml(points, spread_local)
            for part in ('object_collar', 'object_blade', 'object_head'):
                xml = xml.replace(f'<geom name="{part}" type="box"',
                                  f'<geom name="{part}" euler="0 0 {twist}" type="box"')
            return xml
    return Turned(sequence_setup()['geom'], physics, case.get('start', 'hooked'))


class Sequence:
    """Plunges, valves and homes in a row on a variant of the physics object, at a band
    resolution, one :meth:`step` at a time (a case of ``bench/studies/physics_sequences.py``:
    its docstring says what a case holds). ``copy.deepcopy`` of a sequence branches it (the
    world's MuJoCo model and data with it), so that a search runs a shared start once."""

    def __init__(self, case: dict) -> None:
        s = sequence_setup()
        self.case, self.kin, self.left, self.geom = case, s['kin'], s['left'], s['geom']
        self.winding = s['winding']
        kin, left = self.kin, self.left
        self.home = s['home'] if not case.get('home_m') else holding_pose(
            kin, case['home_m'], left, s['home'])
        physics = dataclasses.replace(Resolution.parse(case['res']).apply(s['physics']),
                                      **case.get('physics', {}))
        self.world = _sequence_world(case, physics)
        self.grip, left_pose = kin.gripper_poses(self.home, left)
        self.peg, self.axis = tool_peg(left_pose, physics.peg_offset_m, physics.peg_axis)
        state = advance(self.world, kin, self.home, left, 0.0)
        self.out = [('start', round(state.gli, 3), where_text(state))]
        self.q, self.t0, self.events, self.end = self.home, 0.0, set(), self.grip
        self.w2, self.hands, self.step_hands = -np.inf, [state.hand_distance_m], []
        self.step_tension = []
        self.limits, self.accel, self.margin = kin.arm_limits('right'), 0.0, np.inf
        self.wall_s = 0.0

    def step(self, kind: str, over: dict) -> None:
        """One step: 'plunge' or 'valve' with overrides of config/plunge.yaml's first plunge
        or valve, or 'home' ({'hand_m': H}: the next plunges settle at and return to it);
        PhysicsDiverged passes through."""
        kin, left, wall = self.kin, self.left, time.perf_counter()
        if kind == 'home':
            self.home = holding_pose(kin, over['hand_m'], left, self.q)
            self.grip = kin.gripper_poses(self.home, left)[0]
            return
        if kind == 'plunge':
            poses = pl.plunge_poses(dataclasses.replace(self.winding.first, **over), self.end,
                                    self.peg, self.axis, self.geom, self.grip)
        else:
            poses = pl.valve_poses(dataclasses.replace(self.winding.valve, **over), self.end,
                                   self.geom)
        times, path, _ = ik_path(kin, self.q, poses, rate_hz=RATE_HZ, speed_margin=SPEED_MARGIN)
        worst, _ = pl.ik_errors(kin, path, poses, left)
        if self.case.get('w2cap') is not None:
            path = pl.capped_wrist(path, self.case['w2cap'])
        if self.case.get('accel_limit') is not None:
            # the path as it will be run (capped) retimed to the acceleration limit
            times = retime(path, self.limits.velocity, RATE_HZ, SPEED_MARGIN,
                           self.case['accel_limit'])
        hands, tension = [], []
        for t, qq in zip(times, path):
            state = advance(self.world, kin, qq, left, self.t0 + 1e-3 + t)
            self.events |= set(state.events)
            hands.append(state.hand_distance_m)
            tension.append(np.nan if state.tension_n is None else state.tension_n)
        self.hands += hands
        self.step_hands.append((round(min(hands), 4), round(max(hands), 4)))
        self.step_tension.append((round(float(np.nanmin(tension)), 2),
                                  round(float(np.nanmax(tension)), 2)))
        self.w2 = max(self.w2, float(path[:, 6].max()))
        self.accel = max(self.accel, float(peak_acceleration(times, path).max()))
        self.margin = min(self.margin, float(np.min([path - self.limits.lower,
                                                     self.limits.upper - path])))
        self.q, self.t0 = path[-1], self.t0 + 1e-3 + times[-1]
        self.end = np.eye(4)
        self.end[:3, 3], self.end[:3, :3] = poses[-1]
        self.out.append((kind, round(state.gli, 3), where_text(state),
                         round(worst[0] * 1e3, 2)))
        self.wall_s += time.perf_counter() - wall

    def row(self) -> dict:
        """What physics_sequences.py prints for the steps run so far."""
        return {'name': self.case.get('name', ''), 'res': self.case['res'], 'steps': self.out,
                'events': sorted(self.events), 'w2max': round(self.w2, 3),
                'hand_m': [round(min(self.hands), 4), round(max(self.hands), 4)],
                'hand_m_per_step': self.step_hands, 'tension_n_per_step': self.step_tension,
                'peak_accel_rad_s2': round(self.accel, 2),
                'limit_margin_rad': round(self.margin, 3),
                'wall_s': round(self.wall_s, 1), 'simulated_s': round(self.t0, 1)}


def run_steps(seq: Sequence, steps) -> dict:
    """``steps`` ([kind, overrides] each) run on ``seq`` in turn; its row (a divergence is
    the row's last step)."""
    try:
        for kind, over in steps:
            seq.step(kind, over)
    except PhysicsDiverged as exc:
        seq.out.append(('diverged', str(exc)))
    return seq.row()


def run_sequence(case: dict) -> dict:
    """Plunges, valves and homes in a row on a variant of the physics object, at a band
    resolution: one case of ``bench/studies/physics_sequences.py`` (its docstring says what a
    case holds and what comes back)."""
    return run_steps(Sequence(case), case['steps'])
