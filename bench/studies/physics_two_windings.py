"""How often the manoeuvre winds the physics band twice (issue 16): the plunge, the valve and
the second plunge of config/plunge.yaml, from randomised teacher seeds.

  .venv/bin/python bench/studies/physics_two_windings.py [--seeds 10] [--workers 2]
  .venv/bin/python bench/studies/physics_two_windings.py \
      --figure docs/figures/physics_two_windings.png
  .venv/bin/python bench/studies/physics_two_windings.py --parts
  .venv/bin/python bench/studies/physics_two_windings.py --search [--starts 8] [--population 8]
        [--iterations 5] [--out out/two_windings_search]

``--parts``: what each part does, from the nominal first plunge's end (simulated once, its
world copied for every row, the teacher's speeds): where the band lies along the object
(band nodes within 3 cm of its axis per cm from the held end; the collar is at 6.4 to 7.6 cm,
the blade at 9.4 to 10.6) after the valve at other spins, and the second plunge's GLI with
other roll-backs and roll positions, with the worst IK error and whether the wrist roll
reached its stop.

``--search``: the cross-entropy method over the valve and the second plunge (SEARCH_PARAMS),
each candidate scored by the fraction of starts it winds twice as the teacher would keep it
(under the teacher's 2% draws on its parameters, the same draw per start for every candidate),
the starts being the first plunges of teacher seeds from ``--first-seed`` (100: apart from the
rows' 0 to 9), each simulated once per process and copied; every candidate and its rollouts to
``--out``/rollouts.jsonl. :func:`search_rollout` (one candidate from one start, or without the
noise) is what docs/physics_world.md's session-13 measurements ran.

Each row is the physics teacher's own demonstration (``plunge_teacher.generate`` with two
windings and ``check``: the same draws, path, physics and screening as bags/physics) for
seeds 0..N-1 under one noise setting: the teacher's (every joint of the start off by
N(0, 0.01 rad) and every varied parameter of both plunges and the valve by 2% of its value),
the parameters alone, the start alone; and the nominal manoeuvre at other simulation
resolutions. Per row: how many wound once (the GLI on a plateau between 1.7 and 1.95 for a
second or more) and twice (the end 1.7 to 2.3 above the hooked start, the teacher's test),
and how many passed the whole screening (no event but slip, the IK, the limits).
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

#: (row, teacher setup overrides, physics overrides)
ROWS = (
    ("the teacher's draws (start 0.01 rad, parameters 2%)", {}, {}),
    ('parameters 2% alone', {'start_noise_rad': 0.0}, {}),
    ('start pose 0.01 rad alone', {'param_noise': 0.0}, {}),
)
RESOLUTIONS = ((60, 0.001), (48, 0.0005), (80, 0.0005))


@functools.lru_cache(maxsize=1)
def _setup():
    """Kinematics, scene, the physics and manoeuvre of config/plunge.yaml, the left arm's
    joints and the plunge's home (7,)."""
    from klwind_ros.core.band.scene import load_scene
    from klwind_ros.core.robot.kinematics import BaxterKinematics
    from klwind_ros.teach import plunge_teacher as pt
    from klwind_ros.teach.plunge import load_winding
    from klwind_ros.files import config_path, load_poses
    kin = BaxterKinematics()
    physics, winding = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
    poses = load_poses()
    left = np.asarray(poses['left_hold'])
    home = pt.home_pose(kin, left, np.asarray(poses['start_right']))
    return kin, load_scene(config_path('scene.yaml')), physics, winding, left, home


def one(args) -> dict:
    """One demonstration of two windings: what it did."""
    seed, setup_over, physics_over = args
    from klwind_ros.teach import plunge_teacher as pt
    kin, geom, physics, winding, left, home = _setup()
    physics = dataclasses.replace(physics, **physics_over)
    setup = dataclasses.replace(pt.PhysicsTeacherSetup(), **setup_over)
    demo = pt.generate(seed, geom, physics, winding, kin, left, home, (0.20, 0.46), setup,
                       turns=2)
    problems = pt.check(demo, kin)
    g, dt = demo.gli, float(np.median(np.diff(demo.t_s)))
    once = float(((g > 1.7) & (g < 1.95)).sum() * dt)
    return {'seed': seed, 'start': float(np.median(g[:20])), 'end': float(np.median(g[-20:])),
            'once_s': once, 'problems': problems,
            'events': sorted({e for _, e in demo.events})}


def figure(out: Path) -> Path:
    """Pictures of the nominal manoeuvre (no noise, the teacher's speeds) at its steps."""
    from klwind_ros.core.band.physics import PhysicsWorld, tool_peg
    from klwind_ros.core.band.world import advance
    from klwind_ros.teach import plunge_teacher as pt
    from klwind_ros.teach.plunge import RATE_HZ, plunge_poses, winding_path, winding_poses
    from klwind_ros.job.snapshot import save_strip, snapshot_image
    kin, geom, physics, winding, left, home = _setup()
    times, path, _, _ = winding_path(kin, home, left, geom, physics.peg_offset_m,
                                     physics.peg_axis, winding, 2, home_q=home,
                                     speed_margin=pt.PhysicsTeacherSetup().speed_margin)
    # the steps' ends, in poses (path[k + 1] is pose k's joints)
    grip, left_pose = kin.gripper_poses(home, left)
    peg, axis = tool_peg(left_pose, physics.peg_offset_m, physics.peg_axis)
    n_first = len(plunge_poses(winding.first, grip, peg, axis, geom, grip))
    _, n_valve = winding_poses(winding, 2, grip, peg, axis, geom, grip)
    sec = winding.second
    n_down = round(RATE_HZ * (sec.settle_s + sec.settle_hold_s + sec.enter_s))
    half = n_first + (n_valve - n_first) // 2
    marks = {n_first: 'plunge 1 done', half: 'valve: the blade down the band',
             n_valve: 'valve done', n_valve + n_down: 'plunge 2: pointing down',
             len(path) - 1: 'plunge 2 done'}
    world = PhysicsWorld(geom, physics)
    frames = []
    for k, (t, q) in enumerate(zip(times, path)):
        state = advance(world, kin, q, left, t)
        if k in marks:
            look = 0.5 * (state.rod.mean(axis=0) + state.band.mean(axis=0))
            frames.append((f'{marks[k]}, {t:.1f} s, GLI {state.gli:.2f}',
                           snapshot_image(world, state, look)))
    return save_strip(frames, out, 'two windings: plunge, valve, second plunge '
                      '(config/plunge.yaml)')


def parts() -> int:
    """The ``--parts`` tables (see the module docstring)."""
    import copy

    from klwind_ros.core.band.physics import PhysicsWorld, tool_peg
    from klwind_ros.core.band.world import advance
    from klwind_ros.teach import plunge as pl
    from klwind_ros.teach import plunge_teacher as pt
    from klwind_ros.teach.moves import ik_path
    from klwind_ros.teach.search import where_along
    kin, geom, physics, winding, left, home_q = _setup()
    home, left_pose = kin.gripper_poses(home_q, left)
    peg, axis = tool_peg(left_pose, physics.peg_offset_m, physics.peg_axis)
    margin = pt.PhysicsTeacherSetup().speed_margin
    upper = kin.arm_limits('right').upper[6]

    def run(world, pose_list, q, t0):
        times, path, worst = ik_path(kin, q, pose_list, rate_hz=pl.RATE_HZ,
                                     speed_margin=margin)
        state, events = None, set()
        for t, qq in zip(times, path):
            state = advance(world, kin, qq, left, t0 + t)
            events |= set(state.events)
        return state, sorted(events), worst, path, t0 + times[-1] + 1e-3

    def pose_of(p):
        out = np.eye(4)
        out[:3, 3], out[:3, :3] = p
        return out
    world = PhysicsWorld(geom, physics)
    first = pl.plunge_poses(winding.first, home, peg, axis, geom, home)
    state, events, _, path, t0 = run(world, first, home_q, 0.0)
    end, q_end = pose_of(first[-1]), path[-1]
    print(f'after the first plunge: GLI {state.gli:.2f}, band {where_along(state)}\n')
    print('| valve spin (deg) | GLI after | band along the object (cm: nodes) | IK error '
          '(m, rad) |\n|---|---|---|---|')
    for spin in (0.0, -45.0, 30.0, 52.0, 60.0):
        v = dataclasses.replace(winding.valve, spin_deg=spin)
        s, _, worst, _, _ = run(copy.deepcopy(world), pl.valve_poses(v, end, geom), q_end,
                                t0)
        print(f'| {spin:g} | {s.gli:.2f} | {where_along(s)} | {worst[0]:.4f}, {worst[1]:.3f} |',
              flush=True)
    valve = pl.valve_poses(winding.valve, end, geom)
    state, _, _, path, t1 = run(world, valve, q_end, t0)
    print(f'\nafter the valve: GLI {state.gli:.2f}, band {where_along(state)}\n')
    print('| second plunge | GLI at the end | events | IK error (m, rad) | wrist roll at its '
          'stop |\n|---|---|---|---|---|')
    sec = winding.second
    rows = [('as in config/plunge.yaml', {}), ('roll back -85 deg', {'roll2_deg': -85.0}),
            ('roll back -100 deg', {'roll2_deg': -100.0}),
            ('roll back -65 deg', {'roll2_deg': -65.0}),
            ('roll_at 230 deg', {'roll_at_deg': 230.0}),
            ('roll_at 147 deg (the first plunge\'s)', {'roll_at_deg': 147.0}),
            ('the first plunge again', {f: getattr(winding.first, f) for f in
                                        ('roll_at_deg', 'roll_deg', 'roll2_deg', 'hand_m')})]
    for name, change in rows:
        p2 = pl.plunge_poses(dataclasses.replace(sec, **change), pose_of(valve[-1]), peg, axis,
                             geom, home)
        s, ev, worst, path2, _ = run(copy.deepcopy(world), p2, path[-1], t1)
        stop = path2[:, 6].max() > upper - pl.WRIST_STOP_RAD
        print(f'| {name} | {s.gli:.2f} | {", ".join(ev) or "none"} | {worst[0]:.4f}, '
              f'{worst[1]:.3f} | {"yes" if stop else "no"} |', flush=True)
    return 0


#: what ``search`` varies: (part, parameter, low, high)
SEARCH_PARAMS = (('valve', 'spin_deg', 30.0, 65.0), ('valve', 'hold_s', 0.5, 2.0),
                 ('second', 'roll_at_deg', 225.0, 275.0), ('second', 'roll_deg', 160.0, 195.0),
                 ('second', 'roll2_deg', -95.0, -55.0), ('second', 'hand_m', 0.26, 0.30),
                 ('second', 'push_m', 0.0, 0.08))
_STARTS: dict = {}


def _first_end(seed: int):
    """The physics world after seed ``seed``'s first plunge (the teacher's start and
    first-plunge draws), simulated once per process: (world, joints (7,), time s, gripper
    pose (4, 4), GLI of the hooked band, GLI after)."""
    if seed not in _STARTS:
        from klwind_ros.core.band.physics import PhysicsWorld, tool_peg
        from klwind_ros.core.band.world import advance
        from klwind_ros.teach import plunge as pl
        from klwind_ros.teach import plunge_teacher as pt
        from klwind_ros.teach.moves import ik_path
        kin, geom, physics, winding, left, home = _setup()
        setup = pt.PhysicsTeacherSetup()
        p = pt.draw(seed, winding, (0.20, 0.46), setup)
        start = home + np.asarray(p['start_noise_rad'])
        grip, left_pose = kin.gripper_poses(start, left)
        peg, axis = tool_peg(left_pose, physics.peg_offset_m, physics.peg_axis)
        home_grip = kin.gripper_poses(home, left)[0]
        poses = pl.plunge_poses(p['winding'].first, grip, peg, axis, geom, home_grip)
        times, path, _ = ik_path(kin, start, poses, rate_hz=pl.RATE_HZ,
                                 speed_margin=setup.speed_margin)
        world = PhysicsWorld(geom, physics)
        glis = [advance(world, kin, q, left, t).gli for t, q in zip(times, path)]
        end = np.eye(4)
        end[:3, 3], end[:3, :3] = poses[-1]
        _STARTS[seed] = (world, path[-1], float(times[-1]), end, glis[0], glis[-1])
    return _STARTS[seed]


def search_rollout(args) -> dict:
    """The valve and second plunge of candidate ``x`` (in [-1, 1] over SEARCH_PARAMS), every
    teacher-varied parameter then off by N(0, 2%) (seeded by ``noise_seed``; None: not), from start
    ``seed``'s first plunge: what it did and whether the teacher would keep it."""
    import copy

    from klwind_ros.core.band.physics import tool_peg
    from klwind_ros.core.band.world import advance
    from klwind_ros.teach import plunge as pl
    from klwind_ros.teach import plunge_teacher as pt
    from klwind_ros.teach.moves import ik_path
    x, seed, noise_seed = args
    kin, geom, physics, winding, left, home = _setup()
    world, q, t0, end, gli0, gli1 = _first_end(seed)
    values = _search_values(x)
    rng = np.random.default_rng([0 if noise_seed is None else noise_seed, 17])
    setup = pt.PhysicsTeacherSetup()
    noise = 0.0 if noise_seed is None else setup.param_noise
    valve = pt.varied(dataclasses.replace(winding.valve, **values['valve']), pt.VALVE_VARIED,
                      rng, noise)
    second = pt.varied(dataclasses.replace(winding.second, **values['second']), pt.VARIED, rng,
                       noise)
    _, left_pose = kin.gripper_poses(q, left)
    peg, axis = tool_peg(left_pose, physics.peg_offset_m, physics.peg_axis)
    home_grip = kin.gripper_poses(home, left)[0]
    poses = (pl.valve_poses(valve, end, geom)
             + pl.plunge_poses(second, end, peg, axis, geom, home_grip))
    times, path, _ = ik_path(kin, q, poses, rate_hz=pl.RATE_HZ, speed_margin=setup.speed_margin)
    worst, at_stop = pl.ik_errors(kin, path, poses, left)
    world = copy.deepcopy(world)
    events, gli = set(), gli1
    for t, qq in zip(times, path):
        s = advance(world, kin, qq, left, t0 + 1e-3 + t)
        events |= set(s.events)
        gli = s.gli
    bad = sorted(events & set(pt.FORBIDDEN_EVENTS))
    wound = 1.7 < gli - gli0 < 2.3
    ok = (wound and not bad and max(worst) <= 1e-3
          and at_stop[0] <= pt.STOP_POSITION_ERROR_M)
    return {'seed': seed, 'gli_first': round(gli1, 3), 'gli_end': round(float(gli), 3),
            'events': sorted(events), 'ik': [round(worst[0], 5), round(worst[1], 4)],
            'ik_stop_m': round(at_stop[0], 5), 'ok': bool(ok)}


def _search_values(x) -> dict:
    """Candidate ``x`` (in [-1, 1] per SEARCH_PARAMS) as overrides per part."""
    out: dict = {'valve': {}, 'second': {}}
    for (part, name, lo, hi), c in zip(SEARCH_PARAMS, np.clip(x, -1.0, 1.0)):
        out[part][name] = float(lo + (c + 1.0) * 0.5 * (hi - lo))
    return out


def search(args) -> int:
    """``search``: the cross-entropy method over the valve and the second plunge, each
    candidate scored by how many of the starts (first plunges of teacher seeds
    ``--first-seed`` on, those that wound once) it winds twice under the teacher's 2% noise;
    every rollout to ``--out``/rollouts.jsonl."""
    import json
    _, _, _, winding, _, _ = _setup()
    nominal = {'valve': dataclasses.asdict(winding.valve),
               'second': dataclasses.asdict(winding.second)}
    mean = np.array([2.0 * (nominal[part][n] - lo) / (hi - lo) - 1.0
                     for part, n, lo, hi in SEARCH_PARAMS])
    seeds = list(range(args.first_seed, args.first_seed + args.starts))
    rng = np.random.default_rng(args.seed)
    std = np.full(len(mean), args.std)
    args.out.mkdir(parents=True, exist_ok=True)
    t_start, best = time.monotonic(), None
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool, \
            (args.out / 'rollouts.jsonl').open('a') as log:
        for it in range(args.iterations):
            pop = np.clip(mean + std * rng.standard_normal((args.population, len(mean))), -1, 1)
            if it == 0:
                pop[0] = mean                    # config/plunge.yaml's, for reference
            # the same noise per start for every candidate: they differ only by themselves
            jobs = [(x, s, s) for x in pop for s in seeds]
            results = list(pool.map(search_rollout, jobs))
            scores = []
            for i, x in enumerate(pop):
                rs = results[i * len(seeds):(i + 1) * len(seeds)]
                used = [r for r in rs if 1.7 < r['gli_first'] < 1.95]   # the first wound
                score = (sum(r['ok'] for r in used) / max(len(used), 1)
                         + 0.01 * float(np.mean([min(r['gli_end'], 2.85) for r in used])))
                line = {'iteration': it, 'score': round(score, 4), 'x': x.tolist(),
                        'values': _search_values(x), 'rollouts': rs}
                log.write(json.dumps(line) + '\n')
                log.flush()
                scores.append(score)
                if best is None or score > best['score']:
                    best = line
            order = np.argsort(scores)[::-1][:args.elite]
            mean = 0.7 * pop[order].mean(axis=0) + 0.3 * mean
            std = 0.7 * pop[order].std(axis=0) + 0.3 * std
            print(f'iteration {it + 1}/{args.iterations}: best {scores[order[0]]:.3f}, '
                  f'overall {best["score"]:.3f} ({len(used)} of {len(seeds)} first plunges '
                  'wound once), '
                  f'{time.monotonic() - t_start:.0f} s', flush=True)
    (args.out / 'best.json').write_text(json.dumps(best, indent=1))
    print(f'best: {json.dumps(best["values"])}, score {best["score"]}')
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--seeds', type=int, default=10)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--figure', type=Path, help='draw the nominal manoeuvre there instead')
    p.add_argument('--parts', action='store_true', help='what each part does, instead')
    p.add_argument('--search', action='store_true',
                   help='search the valve and second plunge for robustness, instead')
    p.add_argument('--first-seed', type=int, default=100,
                   help='search: the starts are teacher seeds from here (not the rows\' 0..)')
    p.add_argument('--starts', type=int, default=8, help='search: how many')
    p.add_argument('--iterations', type=int, default=5, help='search')
    p.add_argument('--population', type=int, default=8, help='search')
    p.add_argument('--elite', type=int, default=3, help='search')
    p.add_argument('--std', type=float, default=0.25, help='search: first spread, of [-1, 1]')
    p.add_argument('--seed', type=int, default=0, help='search: its own draws')
    p.add_argument('--out', type=Path, default=REPO / 'out' / 'two_windings_search')
    args = p.parse_args(argv)
    if args.search:
        return search(args)
    if args.parts:
        return parts()
    if args.figure:
        print(f'figure: {figure(args.figure)}')
        return 0
    jobs = [(name, s, setup, phys) for name, setup, phys in ROWS for s in range(args.seeds)]
    jobs += [(f'nominal, {n} nodes, {ts * 1e3:g} ms', 0,
              {'start_noise_rad': 0.0, 'param_noise': 0.0}, {'nodes': n, 'timestep_s': ts})
             for n, ts in RESOLUTIONS]
    t0 = time.monotonic()
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool:
        results = list(pool.map(one, [j[1:] for j in jobs]))
    print(f'{len(jobs)} demonstrations in {time.monotonic() - t0:.0f} s\n')
    print('| condition | wound once | wound twice | passed the screening | the others '
          '(seed: GLI at the end, what the screening said) |\n|---|---|---|---|---|')
    rows: dict[str, list] = {}
    for (name, *_), r in zip(jobs, results):
        rows.setdefault(name, []).append(r)
    for name, rs in rows.items():
        once = sum(r['once_s'] >= 1.0 for r in rs)
        twice = sum(1.7 < r['end'] - r['start'] < 2.3 for r in rs)
        ok = sum(not r['problems'] for r in rs)
        others = '; '.join(f'{r["seed"]}: {r["end"]:.2f}, {" / ".join(r["problems"])}'
                           for r in rs if r['problems']) or '-'
        print(f'| {name} | {once} of {len(rs)} | {twice} of {len(rs)} | {ok} of {len(rs)} | '
              f'{others} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
