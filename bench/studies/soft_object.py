"""A soft object in the physics world (issue 36): how far the band's tension presses it in.

  .venv/bin/python bench/studies/soft_object.py [--hand-m 0.20 0.30 0.45]
      [--band 48 0.001 80 0.0005 96 0.0005] [--png docs/figures/physics_soft_object.png]
  .venv/bin/python bench/studies/soft_object.py --closed-loop MODEL [--png-closed-loop F.png]

The rod world of config/scene.yaml with a soft section (``soft_slats`` 8: rigid slats on
radial springs, the other ``soft_*`` settings at their defaults), the band started hooked,
wound once and wound twice at 0.30 m, moved to each hand distance over 2 s and held 3 s
(``teach.moves.hand_distance_path``). Printed per start, hand distance and band resolution (a
markdown table, the one in ``docs/physics_world.md``): the tension and the compression at the
end (medians of the last second), the largest compression, the events, and what the
arithmetic that chose the stiffness predicts (:func:`predicted_m`). ``--png``: the compression
at the end against the tension.

``--closed-loop MODEL``: a physics model (trained on the rigid object's demonstrations) in the
core closed loop, the planner with its profile's settings, against its own physics world with
the same soft section under the plunge's wraps (``soft_span_m`` up to the collar), one and two
windings at H_ref 0.20, 0.35 and 0.45 m from its demonstrations' start: windings, the hand
distance, tension and compression at the end, the largest compression, the events.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.band.physics import Start, load_physics  # noqa: E402
from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.band.world import advance, make_world  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.files import config_path, load_poses  # noqa: E402
from klwind_ros.teach.moves import hand_distance_path  # noqa: E402


def predicted_m(tension_n: float, turns: int, physics) -> float:
    """The mean compression the stiffness was chosen by: each of the N slats spans 2 pi / N
    of the shaft, so a wrap of tension T presses it in with 2 T sin(pi / N); the band lies on
    the section ``turns`` + 1/2 times (the hooked half wrap and the turns), on average over
    the slats, and each slat's spring gives k per metre."""
    n = physics.soft_slats
    force = (turns + 0.5) * 2 * tension_n * math.sin(math.pi / n)
    return force / physics.soft_stiffness_n_per_m


def hold(start: str, hand_m: float, nodes: int, timestep_s: float, kin, geom, poses) -> dict:
    physics = dataclasses.replace(load_physics(config_path('scene.yaml')), soft_slats=8,
                                  nodes=nodes, timestep_s=timestep_s)
    left, seed = np.array(poses['left_hold']), np.array(poses['start_right'])
    times, path = hand_distance_path(kin, (0.30, hand_m), left, seed, hold_s=3.0)
    world = make_world('physics', geom, physics, start=start)
    t0 = time.monotonic()
    states = [advance(world, kin, q, left, t) for t, q in zip(times, path)]
    last = states[-100:]
    tension = float(np.median([s.tension_n for s in last]))
    return {'start': start, 'hand_m': hand_m, 'nodes': nodes, 'timestep_s': timestep_s,
            'tension_n': tension,
            'compression_m': float(np.median([s.object_compression_m for s in last])),
            'largest_m': max(s.object_compression_m for s in states),
            'gli_start': states[0].gli, 'gli_end': states[-1].gli,
            'events': [e for s in states for e in s.events],
            'predicted_m': predicted_m(tension, Start(start).turns, physics),
            'crush_m': physics.soft_crush_m, 'wall_s': time.monotonic() - t0}


#: the soft section under the plunge's wraps: from the rod base to the collar's near face
PLUNGE_SOFT_SPAN_M = (0.015, 0.064)


def closed_loop(model_path: Path, png: Path | None = None, span=PLUNGE_SOFT_SPAN_M) -> int:
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.core.simulation import run_model
    from klwind_ros.data import bagio, model_file
    from klwind_ros.job.baselines import Condition, condition_config
    model = model_file.load(model_path)
    profile = model.profile
    physics = dataclasses.replace(profile.physics, soft_slats=8, soft_span_m=tuple(span))
    start = bagio.read_joint_states(model.header['data'][0]['bag'], RIGHT_ARM).position[0]
    print(f'{model_path}: {physics.nodes} band nodes at {1000 * physics.timestep_s:g} ms, the '
          f'soft section {tuple(span)} m, crush limit {1000 * physics.soft_crush_m} mm')
    print('| windings wanted / reached | H_ref (m) | final GLI | hand at the end (m) | tension '
          '(N) | compression (mm) | largest (mm) | events |')
    print('|---|---|---|---|---|---|---|---|')
    runs = []
    for windings in (1, 2):
        for hand_ref in (0.20, 0.35, 0.45):
            c = Condition('grid', windings, hand_ref)
            run, _ = run_model(model, condition_config(model, c, profile.planner),
                               profile.case_seconds(windings), world='physics',
                               start_right=np.asarray(start, dtype=float), physics=physics)
            last = slice(-100, None)
            runs.append((c, run))
            print(f'| {windings} / {run.windings(model.levels)} | {hand_ref:.2f} | '
                  f'{run.gli[-1]:.3f} | {np.median(run.hand_m[last]):.3f} | '
                  f'{np.median(run.tension_n[last]):.2f} | '
                  f'{1000 * np.median(run.compression_m[last]):.2f} | '
                  f'{1000 * np.max(run.compression_m):.2f} | '
                  f'{", ".join(dict.fromkeys(e for _, e in run.events)) or "none"} |',
                  flush=True)
    if png:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
        for c, run in runs:
            label = f'{c.windings}:{c.hand_ref_m:.2f}'
            line, = axes[0].plot(run.t_s, run.gli, label=label)
            axes[1].plot(run.t_s, run.hand_m, color=line.get_color())
            axes[2].plot(run.t_s, 1000 * run.compression_m, color=line.get_color())
        axes[2].axhline(1000 * physics.soft_crush_m, color='k', ls=':', label='crush limit')
        axes[0].set_ylabel('GLI')
        axes[0].legend(fontsize=8, ncol=3)
        axes[1].set_ylabel('hand distance (m)')
        axes[2].set_ylabel('compression (mm)')
        axes[2].set_xlabel('time (s)')
        axes[2].legend(fontsize=8)
        axes[0].set_title('The planner against a soft object: GLI, hand distance, compression')
        for ax in axes:
            ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(png, dpi=100)
        print(f'figure: {png}')
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--hand-m', type=float, nargs='+', default=[0.20, 0.30, 0.45])
    parser.add_argument('--band', type=float, nargs='+', default=[48, 0.001, 80, 0.0005, 96,
                                                                  0.0005],
                        help='pairs of band nodes and time step (s)')
    parser.add_argument('--png', type=Path, help='compression against tension')
    parser.add_argument('--closed-loop', type=Path, metavar='MODEL',
                        help='the planner with this physics model against a soft object')
    parser.add_argument('--soft-span-m', type=float, nargs=2, default=PLUNGE_SOFT_SPAN_M,
                        help='with --closed-loop: where the soft section lies, m from the rod '
                        'base (default: up to the collar)')
    parser.add_argument('--png-closed-loop', type=Path,
                        help='GLI, hand distance and compression over time of those runs')
    args = parser.parse_args(argv)
    if args.closed_loop:
        return closed_loop(args.closed_loop, args.png_closed_loop, args.soft_span_m)
    if len(args.band) % 2:
        parser.error('--band: pairs of nodes and time step')
    bands = [(int(args.band[k]), args.band[k + 1]) for k in range(0, len(args.band), 2)]
    kin, geom, poses = BaxterKinematics(), load_scene(config_path('scene.yaml')), load_poses()
    rows = []
    print('| start | hand distance (m) | band | tension (N) | compression (mm) | largest (mm) '
          '| predicted (mm) | GLI start -> end | events |')
    print('|---|---|---|---|---|---|---|---|---|')
    for start in ('hooked', 'wound1', 'wound2'):
        for hand_m in args.hand_m:
            for nodes, step in bands:
                r = hold(start, hand_m, nodes, step, kin, geom, poses)
                rows.append(r)
                print(f'| {start} | {hand_m:.2f} | {nodes} @ {1000 * step:g} ms | '
                      f'{r["tension_n"]:.2f} | {1000 * r["compression_m"]:.2f} | '
                      f'{1000 * r["largest_m"]:.2f} | {1000 * r["predicted_m"]:.2f} | '
                      f'{r["gli_start"]:.2f} -> {r["gli_end"]:.2f} | '
                      f'{", ".join(r["events"]) or "none"} |', flush=True)
    print(f'\ncrush limit {1000 * rows[0]["crush_m"]:.1f} mm; '
          f'{sum(r["wall_s"] for r in rows):.0f} s of simulation')
    if args.png:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for start, marker in (('hooked', 'o'), ('wound1', 's'), ('wound2', '^')):
            for nodes, step in bands:
                mine = [r for r in rows if r['start'] == start and r['nodes'] == nodes]
                ax.plot([r['tension_n'] for r in mine],
                        [1000 * r['compression_m'] for r in mine], marker, ls='-',
                        label=f'{start}, {nodes} @ {1000 * step:g} ms')
        ax.axhline(1000 * rows[0]['crush_m'], color='k', ls=':', label='crush limit')
        ax.set_xlabel('band tension at the end (N)')
        ax.set_ylabel('radial compression (mm)')
        ax.set_title('A soft section under the band: compression against tension')
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(args.png, dpi=100)
        print(f'figure: {args.png}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
