"""Searches for a right-arm motion that winds the physics band, and checks of the one found.

  .venv/bin/python bench/studies/physics_search.py search --family plunge --object collared
        --fork-width-m 0.11 --peg-offset-m 0.06 [--start BEST.json] [--std 0.08]
        [--robust 4] [--iterations 8] [--population 16] [--seed 0] [--out out/search]
  .venv/bin/python bench/studies/physics_search.py nominal     # config/plunge.yaml -> out/plunge/
  .venv/bin/python bench/studies/physics_search.py robust out/plunge/nominal.json [--seeds 10]
        [--noise 0.02]
  .venv/bin/python bench/studies/physics_search.py compare out/plunge/nominal.json
  .venv/bin/python bench/studies/physics_search.py show out/plunge/nominal.json --out strip.png

Families (``--family``), each a motion from the holding pose at 0.30 m (object level, at
right angles to the band, band hooked) that the Baxter's right arm can execute: poses go
through the arm's IK, joints are clipped to the URDF limits (less 0.05 rad) and every step is
stretched until each joint is within its URDF speed limit; the arms' URDF collision
primitives are in the physics world.

- ``joints``: three via-points in joint space, minimum jerk.
- ``pose``: a twist about the band line, a flip across it, a spin about the vertical, each
  about a pivot on the object (the feasibility study's one winding), full-pose IK;
  ``--mount crosswise`` holds the object across the gripper so the twist is a wrist roll.
- ``stir``: the object pointed down at the tool and stirred round a cone leaning toward one
  of the fork's pegs.
- ``plunge``: ``klwind_ros.teach.plunge`` (point down, roll, push the head through
  the crossing, roll back, level): the one that winds (docs/physics_world.md).

Score of a rollout: the physics band's GLI with the object at the end of the hold, minus 1
for a collision event, 1 to 2 for a pose the IK cannot reach (graded by its error), minus
0.5 for contact loss or a fall-off, and GLI 0 if the band's GLI with the arm's chain
(gripper, wrist, forearm, elbow, shoulder, then down to the floor) ever exceeds 0.5: the band
went round the arm, over the held end, which winds the robot, not the object. Hooked, the
GLI is about 0.87 to 0.93; one winding about 1.85, two about 2.9.

``search`` runs the cross-entropy method (a Gaussian over the parameters in [-1, 1], the best
``ELITE`` of each population refit with smoothing) on both cores; ``--robust K`` scores each
candidate by its mean over itself and K - 1 copies with 2% parameter noise and 0.01 rad
start noise. It writes every rollout to ``rollouts.jsonl``, the best to ``best.json`` and the
scores to ``search.png``. ``robust`` replays a motion under parameter noise, start-pose noise
and at other simulation resolutions; ``compare`` changes one part of the design (object, fork
width, the pegs' offset) per row; ``show`` draws a motion frame by frame.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.teach.search import (  # noqa: E402
    PLUNGE_PARAMS, around_arm, family_params, score_of, values_of)

VIA = 3                  # via-points of a motion
HOLD_S = 1.0             # hold at the holding pose after the motion, s
RATE_HZ = 100.0          # joint updates into the physics world
START_HAND_M = 0.30
MARGIN_RAD = 0.05
ELITE = 6
N_PARAMS = VIA * 7 + VIA + 1     # joint offsets, segment durations (VIA + 1, the return)

#: search box: joint offsets (rad) per joint s0 s1 e0 e1 w0 w1 w2 and segment durations (s)
OFFSET_BOX = np.array([0.6, 0.6, 0.8, 0.8, 2.5, 1.6, 3.0])
DURATION_BOX = (0.4, 2.0)


@dataclass
class Rollout:
    score: float
    gli_end: float
    gli_max: float
    events: list
    seconds: float
    illegal_pass: bool


_CTX = {}


def _context(object_shape: str, mount: str = 'along', fork_m: float = 0.0,
             peg_offset_m: float | None = None, resolution: tuple | None = None):
    """Kinematics, scene, physics settings and the start pose, built once per process.

    ``mount``: 'along' holds the object along the gripper's approach axis (the scene's
    default, the holding pose of the physics checks: right gripper 0.30 m above the left,
    object horizontal); 'crosswise' holds it along the gripper's x axis with the approach
    axis pointing down the band line at the tool, so that a twist about the band line is a
    roll of the last wrist joint."""
    key = (object_shape, mount, fork_m, peg_offset_m, resolution)
    if _CTX.get('key') == key:
        return _CTX
    import dataclasses

    from klwind_ros.core.band.physics import load_physics
    from klwind_ros.core.band.scene import load_scene
    from klwind_ros.core.robot.ik import ArmIK
    from klwind_ros.core.robot.kinematics import BaxterKinematics
    from klwind_ros.teach.moves import holding_pose
    from klwind_ros.files import config_path, load_poses
    kin = BaxterKinematics()
    poses = load_poses()
    left = np.array(poses['left_hold'])
    seed = np.array(poses['start_right'])
    geom = load_scene(config_path('scene.yaml'))
    if mount == 'along':
        q0 = holding_pose(kin, START_HAND_M, left, seed)
    else:
        geom = dataclasses.replace(geom, rod_direction=(1.0, 0.0, 0.0))
        _, left_pose = kin.gripper_poses(seed, left)
        target = left_pose[:3, 3] + np.array([0.0, 0.0, START_HAND_M])
        best = None
        for psi in np.radians(np.arange(0.0, 360.0, 15.0)):
            x = np.array([math.cos(psi), math.sin(psi), 0.0])
            z = np.array([0.0, 0.0, -1.0])
            rotation = np.column_stack([x, np.cross(z, x), z])
            # the w2 roll in the middle of its range, so the twist can go either way
            r = ArmIK(kin, 'right', seed).solve_pose(seed, target, rotation, iterations=300)
            if r.position_error_m < 1e-4 and r.direction_error_rad < 1e-3:
                if best is None or abs(r.q[6]) < abs(best[6]):
                    best = r.q
        if best is None:
            raise RuntimeError('crosswise start: out of reach')
        q0 = best
    physics = dataclasses.replace(load_physics(config_path('scene.yaml')),
                                  object_shape=object_shape, fork_width_m=fork_m)
    if peg_offset_m is not None:
        physics = dataclasses.replace(physics, peg_offset_m=peg_offset_m)
    if resolution is not None:          # (band nodes, timestep in s)
        physics = dataclasses.replace(physics, nodes=resolution[0], timestep_s=resolution[1])
    _CTX.update(key=key, kin=kin, left=left, q0=q0, geom=geom, physics=physics,
                limits=kin.arm_limits('right'))
    return _CTX


def path_of(params: np.ndarray, q0: np.ndarray, limits) -> tuple[np.ndarray, np.ndarray]:
    """Times (N,) s and joints (N, 7) of the motion ``params`` (N_PARAMS,) in [-1, 1]:
    via-points within the box, clipped to the limits, segments slowed to the speed limits."""
    from klwind_ros.teach.moves import min_jerk
    p = np.clip(np.asarray(params, dtype=float), -1.0, 1.0)
    offsets = p[:VIA * 7].reshape(VIA, 7) * OFFSET_BOX
    lo, hi = DURATION_BOX
    durations = lo + (p[VIA * 7:] + 1.0) * 0.5 * (hi - lo)
    lower, upper = limits.lower + MARGIN_RAD, limits.upper - MARGIN_RAD
    points = [q0] + [np.clip(q0 + o, lower, upper) for o in offsets] + [q0]
    times, path = [0.0], [q0]
    for a, b, d in zip(points[:-1], points[1:], durations):
        # minimum jerk peaks at 1.875 times the mean speed
        d = max(d, float(np.max(1.875 * np.abs(b - a) / limits.velocity)) * 1.05)
        n = max(int(math.ceil(d * RATE_HZ)), 1)
        s = min_jerk(np.arange(1, n + 1) / n)
        path.extend(a + s[:, None] * (b - a))
        times.extend(times[-1] + np.arange(1, n + 1) / RATE_HZ)
    n = int(round(HOLD_S * RATE_HZ))
    path.extend([q0] * n)
    times.extend(times[-1] + np.arange(1, n + 1) / RATE_HZ)
    return np.array(times), np.array(path)


def pose_path_of(params, q0, kin, left, geom):
    """Times (N,) s, joints (N, 7) and the worst IK error (m, rad) of the pose-family
    motion ``params`` (len(POSE_PARAMS),) in [-1, 1]: a twist about the vertical, a flip
    about the horizontal axis across the object, a spin about the vertical (each about a
    pivot on the object, minimum jerk), then the hand back to its start position with the
    orientation kept, and a hold. Each pose goes through the arm's full-pose IK (seeded with
    the last); each step lasts long enough for every joint to stay within its speed limit."""
    from klwind_ros.core.band.scene import object_mount
    from klwind_ros.teach.moves import ik_path, min_jerk
    from klwind_ros.teach.plunge import rotation_about
    v = values_of('pose', params)
    mount = object_mount(geom)
    pose, _ = kin.gripper_poses(q0, left)
    p_start, r_start = pose[:3, 3].copy(), pose[:3, :3].copy()
    vertical = np.array([0.0, 0.0, 1.0])
    poses = []                         # (position, rotation) per 10 ms
    p_cur, r_cur = p_start.copy(), r_start.copy()

    def phase(axis_fn, angle_deg, seconds, pivot_m, dz_m=0.0):
        nonlocal p_cur, r_cur
        axis = axis_fn(r_cur @ mount)
        pivot = p_cur + pivot_m * (r_cur @ mount)[:, 2]
        n = max(int(round(seconds * RATE_HZ)), 1)
        for a in min_jerk(np.arange(1, n + 1) / n):
            turn = rotation_about(axis, math.radians(angle_deg) * a)
            poses.append((pivot + turn @ (p_cur - pivot) + np.array([0, 0, dz_m * a]),
                          turn @ r_cur))
        p_cur, r_cur = poses[-1]

    def across(r):
        a = np.cross(vertical, r[:, 2])
        return a if np.linalg.norm(a) > 1e-6 else r[:, 0]

    phase(lambda r: vertical, v['twist_deg'], v['twist_s'], v['twist_pivot_m'])
    phase(across, v['flip_deg'], v['flip_s'], v['flip_pivot_m'], v['flip_dz_m'])
    phase(lambda r: vertical, v['spin_deg'], v['spin_s'], v['spin_pivot_m'])
    n = max(int(round(v['back_s'] * RATE_HZ)), 1)
    p_from = p_cur
    for a in min_jerk(np.arange(1, n + 1) / n):
        poses.append((p_from + a * (p_start - p_from), r_cur))
    poses += [poses[-1]] * int(round(HOLD_S * RATE_HZ))
    return ik_path(kin, q0, poses, rate_hz=RATE_HZ)


def stir_path_of(params, q0, kin, left, geom, physics):
    """Times (N,) s, joints (N, 7) and the worst IK error of the stir-family motion: from
    the holding pose, the object turns to point down at the tool (tilted ``tilt_deg`` off
    the band line, toward ``phase_deg`` about it, the cone's axis leaning ``lean_deg``
    toward one peg) with the hand ``hand_m`` above the left gripper, stirs ``turn_deg``
    round the cone, and turns back to the holding pose. Direction IK (the roll is free)."""
    from klwind_ros.core.band.physics import tool_peg
    from klwind_ros.teach.moves import ik_path, min_jerk
    v = values_of('stir', params)
    right, left_pose = kin.gripper_poses(q0, left)
    start_p, start_u = right[:3, 3].copy(), right[:3, 2].copy()
    peg, axis_peg = tool_peg(left_pose, physics.peg_offset_m, physics.peg_axis)
    down = peg - start_p
    down /= np.linalg.norm(down)
    spread = np.cross(axis_peg, -down)
    spread /= np.linalg.norm(spread)
    lean = math.radians(v['lean_deg'])
    centre = math.cos(lean) * down + math.sin(lean) * spread
    e1 = spread - np.dot(spread, centre) * centre
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(centre, e1)
    tilt = math.radians(v['tilt_deg'])

    def cone(psi):
        return math.cos(tilt) * centre + math.sin(tilt) * (math.cos(psi) * e1
                                                           + math.sin(psi) * e2)
    hand = left_pose[:3, 3] + np.array([0.0, 0.0, v['hand_m']])
    psi0 = math.radians(v['phase_deg'])
    targets = []
    for seconds, fn in ((v['enter_s'], lambda a: (start_p + a * (hand - start_p),
                                                  _slerp(start_u, cone(psi0), a))),
                        (abs(v['turn_deg']) / 360.0 * v['turn_s'],
                         lambda a: (hand, cone(psi0 + math.radians(v['turn_deg']) * a))),
                        (v['leave_s'], lambda a: (hand + a * (start_p - hand),
                                                  _slerp(cone(psi0 + math.radians(
                                                      v['turn_deg'])), start_u, a)))):
        n = max(int(round(seconds * RATE_HZ)), 1)
        for a in min_jerk(np.arange(1, n + 1) / n):
            targets.append(fn(a))
    targets += [targets[-1]] * int(round(HOLD_S * RATE_HZ))
    return ik_path(kin, q0, targets, full_pose=False, rate_hz=RATE_HZ)


def plunge_path_of(params, q0, kin, left, geom, physics, passes: int = 1,
                   second: bool = False, home_q=None):
    """The plunge (klwind_ros.teach.plunge) with the parameters ``params`` in [-1, 1]
    (PLUNGE_PARAMS' ranges), ``passes`` times; with ``second``, config/plunge.yaml's plunge
    first and then this one (a search for the second winding): times, joints, IK error."""
    from klwind_ros.teach.plunge import Plunge, load_plunge, plunge_path
    from klwind_ros.files import config_path
    this = Plunge(**values_of('plunge', params))
    plunges = [load_plunge(config_path('plunge.yaml'))[1], this] if second else [this] * passes
    return plunge_path(kin, q0, left, geom, physics.peg_offset_m, physics.peg_axis, plunges,
                       home_q)


def _slerp(a, b, x):
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    omega = math.acos(float(np.clip(np.dot(a, b), -1.0, 1.0)))
    if omega < 1e-9:
        return b
    return (math.sin((1 - x) * omega) * a + math.sin(x * omega) * b) / math.sin(omega)


def rollout(params, object_shape: str = 'collared', start_noise_rad: float = 0.0,
            noise_seed: int = 0, keep_states: bool = False, family: str = 'pose',
            mount: str = 'along', frames: int = 0, fork_m: float = 0.0,
            peg_offset_m: float | None = None, passes: int = 1,
            resolution: tuple | None = None):
    """One motion in the physics world; a :class:`Rollout` (and the states if asked, and
    ``frames`` pictures evenly spread over the motion, as (caption, image))."""
    from klwind_ros.core.band.physics import PhysicsDiverged
    from klwind_ros.core.band.world import advance, make_world
    ctx = _context(object_shape, mount, fork_m, peg_offset_m, resolution)
    kin, left, q0 = ctx['kin'], ctx['left'], ctx['q0']
    if start_noise_rad:
        rng = np.random.default_rng(noise_seed)
        q0 = q0 + rng.normal(0.0, start_noise_rad, 7)
    ik_error = (0.0, 0.0)
    if family == 'pose':
        times, path, ik_error = pose_path_of(params, q0, kin, left, ctx['geom'])
    elif family in ('plunge', 'second'):
        # by way of the holding pose without noise: the teacher's home
        times, path, ik_error = plunge_path_of(params, q0, kin, left, ctx['geom'],
                                               ctx['physics'], passes, family == 'second',
                                               ctx['q0'])
    elif family == 'stir':
        times, path, ik_error = stir_path_of(params, q0, kin, left, ctx['geom'],
                                             ctx['physics'])
    else:
        times, path = path_of(params, q0, ctx['limits'])
    world = make_world('physics', ctx['geom'], ctx['physics'])
    t0 = time.monotonic()
    states, arm_gli, events = [], [], []
    shots = set(np.linspace(0, len(times) - 1, frames).round().astype(int)) if frames else ()
    pictures = []
    try:
        for k, (t, q) in enumerate(zip(times, path)):
            s = advance(world, kin, q, left, t)
            events += s.events
            if k in shots:
                lookat = 0.5 * (s.rod.mean(axis=0) + s.band.mean(axis=0))
                pictures.append((f'{t:.1f} s, GLI {s.gli:.2f}',
                                 world.render(480, 360, azimuth_deg=160, elevation_deg=-15,
                                              distance_m=0.6, lookat=lookat)))
            arm_gli.append(around_arm(kin, q, left, s.band))
            states.append(s if keep_states else s.gli)
    except PhysicsDiverged:
        events.append('diverged')
    g = np.array([x.gli if keep_states else x for x in states])
    illegal = bool(len(arm_gli) and np.max(np.abs(arm_gli)) > 0.5)
    end = abs(float(g[-1])) if len(g) and 'diverged' not in events else 0.0
    score = score_of(end, events, illegal, ik_error)
    r = Rollout(score=round(score, 4), gli_end=round(end, 4),
                gli_max=round(float(np.max(np.abs(g))) if len(g) else 0.0, 4),
                events=sorted(set(events)), seconds=round(time.monotonic() - t0, 2),
                illegal_pass=illegal)
    if frames:
        return r, pictures
    return (r, times, path, states) if keep_states else r


def _job(args):
    params, shape, family, mount, fork_m, offset_m, start_noise, noise_seed = args
    return rollout(params, shape, start_noise, noise_seed, family=family, mount=mount,
                   fork_m=fork_m, peg_offset_m=offset_m)


def params_of(best: dict, family: str | None = None) -> np.ndarray:
    """The parameters in [-1, 1] of a best.json, encoded again from its values where it has
    them (the search ranges may have moved since it was written)."""
    family = family or best.get('family', 'pose')
    if best.get('values') and family != 'joints':
        return np.array([2 * (best['values'][n] - lo) / (hi - lo) - 1
                         for n, lo, hi in family_params(family)])
    return np.array(best['params'])


def search(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    n_params = N_PARAMS if args.family == 'joints' else len(family_params(args.family))
    mean = np.zeros(n_params)
    if args.start:
        mean = params_of(json.loads(Path(args.start).read_text()), args.family)
    std = np.full(n_params, args.std)
    best = None
    history = []
    log = (out / 'rollouts.jsonl').open('a')
    t_start = time.monotonic()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for it in range(args.iterations):
            pop = np.clip(mean + std * rng.standard_normal((args.population, n_params)),
                          -1, 1)
            # each candidate is scored by the mean over ``--robust`` copies: itself, then
            # copies with 2% noise on its parameters and 0.01 rad on the start pose (the same
            # noise for every candidate of an iteration: common random numbers)
            copies = [(np.zeros(n_params), 0.0, 0)]
            copies += [(0.04 * rng.standard_normal(n_params), 0.01, int(rng.integers(1 << 30)))
                       for _ in range(args.robust - 1)]
            jobs = [(p + dp, args.object, args.family, args.mount, args.fork_width_m,
                     args.peg_offset_m, sn, sd) for p in pop for dp, sn, sd in copies]
            flat = list(pool.map(_job, jobs))
            results = [flat[k * len(copies)] for k in range(len(pop))]
            scores = np.array([np.mean([r.score for r in flat[k * len(copies):
                                                               (k + 1) * len(copies)]])
                               for k in range(len(pop))])
            order = np.argsort(-scores)
            elite = pop[order[:ELITE]]
            mean = 0.3 * mean + 0.7 * elite.mean(axis=0)
            std = 0.3 * std + 0.7 * elite.std(axis=0) + 0.02
            for p, r, sc in zip(pop, results, scores):
                log.write(json.dumps({'iteration': it, 'params': p.tolist(),
                                      'robust_score': round(float(sc), 4),
                                      **r.__dict__}) + '\n')
                if best is None or sc > best[2]:
                    best = (p, r, float(sc))
            log.flush()
            history.append(scores)
            top = results[order[0]]
            print(f'iteration {it + 1}/{args.iterations}: best {scores.max():.3f} (GLI '
                  f'{top.gli_end:.3f}, {",".join(top.events) or "no event"}), median '
                  f'{np.median(scores):.3f}, overall best {best[2]:.3f}, '
                  f'{time.monotonic() - t_start:.0f} s', flush=True)
            (out / 'best.json').write_text(json.dumps(
                {'object': args.object, 'family': args.family, 'mount': args.mount,
                 'fork_width_m': args.fork_width_m, 'peg_offset_m': args.peg_offset_m,
                 'params': best[0].tolist(), 'robust_score': best[2],
                 'values': None if args.family == 'joints' else values_of(args.family,
                                                                         best[0]),
                 **best[1].__dict__},
                indent=1))
    _plot(history, out / 'search.png', args.object)
    return 0


def _plot(history, path: Path, shape: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for it, scores in enumerate(history):
        ax.plot(np.full(len(scores), it + 1), scores, '.', color='0.6', ms=3)
    ax.plot(np.arange(1, len(history) + 1), [s.max() for s in history], 'o-', label='best')
    ax.axhline(0.93, ls=':', color='k', lw=1, label='hooked (0.93)')
    ax.axhline(1.9, ls='--', color='g', lw=1, label='wound once (1.9)')
    ax.set_xlabel('CEM iteration')
    ax.set_ylabel('score (end GLI less penalties)')
    ax.set_title(f'Winding search in the physics world ({shape} object)')
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def robust(args) -> int:
    best = json.loads(Path(args.best).read_text())
    params = params_of(best)
    rng = np.random.default_rng(1)
    jobs = [('exact', params, 0.0, 0)]
    if args.relative:
        # each value times (1 + noise * N(0, 1)): the "2% noise on its parameters"
        names = [n for n, _, _ in family_params(best['family'])]
        for k in range(args.seeds):
            values = {n: best['values'][n] * (1 + args.noise * rng.standard_normal())
                      for n in names}
            jobs.append((f'{args.noise:g} of each value #{k}',
                         params_of({'values': values}, best['family']), 0.0, 0))
    else:
        # noise * 2 in [-1, 1] units: ``noise`` of each parameter's search range
        jobs += [(f'noise {args.noise:g} of the range #{k}', params + args.noise * 2 *
                  rng.standard_normal(len(params)), 0.0, 0) for k in range(args.seeds)]
    jobs += [(f'start seed {k}', params, 0.01, k) for k in range(args.seeds)]
    jobs = [(name, p, sn, sd, None) for name, p, sn, sd in jobs]
    jobs += [(f'{n} nodes, {dt * 1000:g} ms', params, 0.0, 0, (n, dt))
             for n, dt in RESOLUTIONS]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(rollout, p, best['object'], sn, sd, False,
                               best.get('family', 'pose'), best.get('mount', 'along'), 0,
                               best.get('fork_width_m', 0.0), best.get('peg_offset_m'), 1, res)
                   for _, p, sn, sd, res in jobs]
        for (name, *_), f in zip(jobs, futures):
            r = f.result()
            print(f'| {name} | {r.gli_end:.3f} | {r.gli_max:.3f} | '
                  f'{", ".join(r.events) or "none"} |', flush=True)
    return 0


#: the simulation resolutions of ``robust`` (band nodes, timestep s) beyond the default
RESOLUTIONS = ((60, 0.001), (48, 0.0005), (80, 0.0005))

#: the rows of ``compare``: what each part of the design does (object, fork width, tool
#: offset), the nominal motion otherwise unchanged
COMPARE_ROWS = (('collared', 0.11, 0.08), ('rod', 0.11, 0.08), ('headed', 0.11, 0.08),
                ('collared_stick', 0.11, 0.08), ('spool', 0.11, 0.08), ('collared', 0.0, 0.08),
                ('collared', 0.05, 0.08), ('collared', 0.08, 0.08), ('collared', 0.14, 0.08),
                ('collared', 0.11, 0.06), ('collared', 0.11, 0.03))


def compare(args) -> int:
    best = json.loads(Path(args.best).read_text())
    params = params_of(best)
    print('| object | fork width (m) | pegs beyond the fingertips (m) | GLI at the end | '
          'largest GLI | events |')
    print('|---|---|---|---|---|---|')
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(rollout, params, shape, 0.0, 0, False, best['family'],
                               best.get('mount', 'along'), 0, fork, offset)
                   for shape, fork, offset in COMPARE_ROWS]
        for (shape, fork, offset), f in zip(COMPARE_ROWS, futures):
            r = f.result()
            print(f'| {shape} | {fork:g} | {offset:g} | {r.gli_end:.3f} | {r.gli_max:.3f} | '
                  f'{", ".join(r.events) or "none"} |', flush=True)
    return 0


def nominal(args) -> int:
    """config/plunge.yaml's plunge and physics in this bench's encoding (a best.json)."""
    import dataclasses

    from klwind_ros.teach.plunge import load_plunge
    from klwind_ros.files import config_path
    physics, plunge = load_plunge(config_path('plunge.yaml'), config_path('scene.yaml'))
    values = dataclasses.asdict(plunge)
    params = [2 * (values[n] - lo) / (hi - lo) - 1 for n, lo, hi in PLUNGE_PARAMS]
    if max(abs(x) for x in params) > 1:
        print('config/plunge.yaml: a value outside this bench\'s search ranges',
              file=sys.stderr)
        return 2
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({'object': physics.object_shape, 'family': 'plunge',
                               'mount': 'along', 'fork_width_m': physics.fork_width_m,
                               'peg_offset_m': physics.peg_offset_m, 'params': params,
                               'values': values}, indent=1))
    print(f'wrote {out}')
    return 0


def show(args) -> int:
    from klwind_ros.job.snapshot import save_strip
    best = json.loads(Path(args.best).read_text())
    r, pictures = rollout(params_of(best), best['object'],
                          family=best.get('family', 'pose'), mount=best.get('mount', 'along'),
                          frames=args.frames, fork_m=best.get('fork_width_m', 0.0),
                          peg_offset_m=best.get('peg_offset_m'))
    path = save_strip(pictures, Path(args.out), f'{best["object"]} object, '
                      f'{best.get("mount", "along")}: GLI {r.gli_end:.2f} at the end, events '
                      f'{", ".join(r.events) or "none"}')
    print(r)
    print(f'figure: {path}')
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    s = sub.add_parser('search')
    s.add_argument('--object', default='collared')
    s.add_argument('--iterations', type=int, default=20)
    s.add_argument('--population', type=int, default=32)
    s.add_argument('--seed', type=int, default=0)
    s.add_argument('--family', choices=('pose', 'stir', 'plunge', 'second', 'joints'),
                   default='pose')
    s.add_argument('--fork-width-m', type=float, default=0.0,
                   help='two pegs this far apart on the left tool (0: one peg)')
    s.add_argument('--peg-offset-m', type=float, default=None,
                   help="the tool's pegs beyond the left fingertips (default: the scene's)")
    s.add_argument('--mount', choices=('along', 'crosswise'), default='along')
    s.add_argument('--start', help='a best.json to start the search from')
    s.add_argument('--std', type=float, default=0.5)
    s.add_argument('--robust', type=int, default=1,
                   help='score each candidate by the mean over this many noisy copies')
    s.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    s.add_argument('--out', default='out/search')
    r = sub.add_parser('robust')
    r.add_argument('best')
    r.add_argument('--seeds', type=int, default=10)
    r.add_argument('--noise', type=float, default=0.02)
    r.add_argument('--relative', action='store_true',
                   help='noise relative to each value, not to the search range')
    r.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    c = sub.add_parser('compare')
    c.add_argument('best')
    c.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    n = sub.add_parser('nominal')
    n.add_argument('--out', default='out/plunge/nominal.json')
    v = sub.add_parser('show')
    v.add_argument('best')
    v.add_argument('--frames', type=int, default=6)
    v.add_argument('--out', default='out/search/show.png')
    args = parser.parse_args()
    return {'search': search, 'robust': robust, 'show': show, 'compare': compare,
            'nominal': nominal}[args.command](args)


if __name__ == '__main__':
    sys.exit(main())
