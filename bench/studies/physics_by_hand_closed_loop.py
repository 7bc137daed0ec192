"""The planner in closed loop (the core loop, no ROS) on a model of the demonstrations wound at
their own hand distance (issue 29, a first look at deliver 4): windings x H_ref in the physics
world the model carries (its header's physics: 80 nodes / 0.5 ms for bags/physics_by_hand).

  .venv/bin/python -m klwind_ros.trainer bags/physics_by_hand/demo_* -o out/by_hand_model.npz
  .venv/bin/python bench/studies/physics_by_hand_closed_loop.py out/by_hand_model.npz
      [--start-bag bags/physics/demo_00] [--hands 0.20 0.30 0.35] [--windings 1 2]
      [--seconds 25 40] [--workers 2] [--out out/by_hand_closed_loop.jsonl]

Each run starts at the first pose of ``--start-bag`` (default the shipped physics set's first
demonstration: the plunge's home at 0.30 m, one start for every case, as the main job's physics
rows) with the planner settings of the model's profile and ``windings`` and ``H_ref`` set;
``--seconds`` per windings (1 and 2). Per run, one JSON line: the count reached (nearest level),
the final GLI and its distance from w_ref, the hand-distance RMSE over the whole run and after
the approach (from the first tick within 1 cm of H_ref, issue 11's reading), the approach's
duration, the final hand distance and its range, the median band tension, the events, and the
GLI and hand distance every 0.1 s. A study tool: the main job's physics rows do not use this
model yet.
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))


def closed_loop(job: tuple) -> dict:
    """One case: (model path, windings, H_ref m, seconds, start bag)."""
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.robot.arm import Disturbance
    from klwind_ros.core.simulation import run_model
    from klwind_ros.data import model_file
    from klwind_ros.simulate import bag_start
    path, windings, hand_ref, seconds, start_bag = job
    model = model_file.load(path)
    profile = model.profile
    config = PlannerConfig(**{**profile.planner, 'windings': windings, 'H_ref': hand_ref}
                           ).scaled_to(float(model.header['rate_hz']))
    run, ctrl = run_model(model, config, seconds, 'physics', Disturbance(),
                          bag_start(Path(start_bag)), physics=profile.physics)
    t, g, h = run.t_s, run.gli, run.hand_m
    k, after = run.approach_tick(hand_ref), run.hand_rmse_after_approach_m(hand_ref)
    return {'windings': windings, 'H_ref_m': hand_ref, 'start_bag': str(start_bag),
            'resolution': f'{profile.physics.nodes}@{profile.physics.timestep_s * 1e3:g}',
            'reached': run.windings(model.levels), 'gli_final': round(float(g[-1]), 3),
            'gli_error': round(float(abs(g[-1] - ctrl.w_ref_)), 3),
            'rmse_whole_m': round(run.hand_rmse_m(hand_ref), 4),
            'rmse_after_approach_m': None if after is None else round(after, 4),
            'approach_s': None if k is None else round(float(t[k]), 2),
            'hand_final_m': round(float(h[-1]), 3),
            'hand_range_m': [round(float(h.min()), 3), round(float(h.max()), 3)],
            'tension_median_n': round(float(np.nanmedian(run.tension_n)), 2),
            'events': sorted({e for _, e in run.events}),
            'trace': {'t_s': t[::10].round(2).tolist(), 'gli': g[::10].round(3).tolist(),
                      'hand_m': h[::10].round(4).tolist()}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('model', type=Path)
    p.add_argument('--start-bag', type=Path, default=REPO / 'bags' / 'physics' / 'demo_00')
    p.add_argument('--hands', type=float, nargs='+', default=[0.20, 0.30, 0.35])
    p.add_argument('--windings', type=int, nargs='+', choices=(1, 2), default=[1, 2])
    p.add_argument('--seconds', type=float, nargs=2, default=[25.0, 40.0],
                   metavar=('ONCE', 'TWICE'))
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--out', type=Path, default=Path('out') / 'by_hand_closed_loop.jsonl')
    args = p.parse_args(argv)
    jobs = [(str(args.model), w, h, args.seconds[w - 1], str(args.start_bag))
            for w in args.windings for h in args.hands]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool, \
            args.out.open('w') as out:
        for row in pool.map(closed_loop, jobs):
            out.write(json.dumps(row) + '\n')
            out.flush()
            print(json.dumps({k: v for k, v in row.items() if k != 'trace'}), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
