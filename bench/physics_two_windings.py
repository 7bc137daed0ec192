"""How often the manoeuvre winds the physics band twice (issue 16): the plunge, the valve and
the second plunge of config/plunge.yaml, from randomised teacher seeds.

  .venv/bin/python bench/physics_two_windings.py [--seeds 10] [--workers 2]
  .venv/bin/python bench/physics_two_windings.py --figure docs/figures/physics_two_windings.png
  .venv/bin/python bench/physics_two_windings.py --parts

``--parts``: what each part does, from the nominal first plunge's end (simulated once, its
world copied for every row, the teacher's speeds): where the band lies along the object
(band nodes within 3 cm of its axis per cm from the held end; the collar is at 6.4 to 7.6 cm,
the blade at 9.4 to 10.6) after the valve at other spins, and the second plunge's GLI with
other roll-backs and roll positions, with the worst IK error and whether the wrist roll
reached its stop.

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
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

#: (row, teacher setup overrides, physics overrides)
ROWS = (
    ("the teacher's draws (start 0.01 rad, parameters 2%)", {}, {}),
    ('parameters 2% alone', {'start_noise_rad': 0.0}, {}),
    ('start pose 0.01 rad alone', {'param_noise': 0.0}, {}),
)
RESOLUTIONS = ((60, 0.001), (48, 0.0005), (80, 0.0005))


def _setup():
    """Kinematics, scene, the physics and manoeuvre of config/plunge.yaml, the left arm's
    joints and the plunge's home (7,)."""
    from klwind_ros.core.band.scene import load_scene
    from klwind_ros.core.robot.kinematics import BaxterKinematics
    from klwind_ros.core.synthetic import plunge_teacher as pt
    from klwind_ros.core.synthetic.plunge import load_winding
    from klwind_ros.data.config import config_path, load_poses
    kin = BaxterKinematics()
    physics, winding = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
    poses = load_poses()
    left = np.asarray(poses['left_hold'])
    home = pt.home_pose(kin, left, np.asarray(poses['start_right']))
    return kin, load_scene(config_path('scene.yaml')), physics, winding, left, home


def one(args) -> dict:
    """One demonstration of two windings: what it did."""
    seed, setup_over, physics_over = args
    from klwind_ros.core.synthetic import plunge_teacher as pt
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
    from klwind_ros.core.synthetic import plunge_teacher as pt
    from klwind_ros.core.synthetic.plunge import RATE_HZ, plunge_poses, winding_path, winding_poses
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
    from klwind_ros.core.synthetic import plunge as pl
    from klwind_ros.core.synthetic import plunge_teacher as pt
    from klwind_ros.core.synthetic.moves import ik_path
    sys.path.insert(0, str(REPO / 'bench'))
    from physics_second_winding import where_along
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--seeds', type=int, default=10)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--figure', type=Path, help='draw the nominal manoeuvre there instead')
    p.add_argument('--parts', action='store_true', help='what each part does, instead')
    args = p.parse_args(argv)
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
