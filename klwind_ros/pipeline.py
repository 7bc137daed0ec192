"""The main job: the klwind_ros pipeline on the mock Baxter, on the embedded demonstrations.

  python -m klwind_ros.pipeline [--out DIR] [--states 2000] [--cases 1:0.35 2:0.35 ...]

  1. record: mock_baxter replays a shipped demonstration (bags/demo_00) on /robot/joint_states
     at 1 kHz, its winding world publishes the band polygon on /klwind/band, and the recorder
     records both, each node in its own process over DDS; the recording is checked against
     the demonstration (every joint-state message, same positions, same order);
  2. train: the trainer turns the ten shipped demonstrations into the HMM free dynamics
     (K = 2000 by default) and writes model.npz;
  3. plan: for each case (windings:H_ref), mock_baxter in servo mode with its winding world
     and the planner run in closed loop from the first pose of demo_00, recorded by the
     recorder (joint states, band polygons, commands);
  4. report: per case the windings reached, the final GLI and |w_T - w_ref|, the hand-distance
     RMSE, compatibility events, and any command outside the URDF limits, in a table; GLI
     and hand distance over time for all cases as in the paper's Fig. 6, and the band and
     object at the end of each case as in Fig. 7.

The nodes run in a private ROS domain (not the one of any robot on the network) unless
``--domain-id`` is given. The last lines printed name the output folder.
"""
from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

import numpy as np

from . import bagio
from .band_series import BandSeries, read_band_series
from .core.joints import RIGHT_ARM
from .core.kinematics import BaxterKinematics
from .core.scene import load_scene
from .nodeutil import config_path
from .processes import closed_loop, node_env, record_replay

REPO = Path(__file__).resolve().parents[1]
DEMOS = sorted((REPO / 'bags').glob('demo_*'))


def plot_demo(series: BandSeries, title: str, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    joints = series.joints
    t_joint = (joints.stamp_ns - series.stamp_ns[0]) * 1e-9
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(series.t_s, series.gli, color='tab:blue')
    axes[0].set_ylabel('GLI')
    axes[0].set_title(f'{title}: a) GLI, b) hand distance, c) right arm')
    axes[1].plot(series.t_s, series.hand_distance_m, color='tab:red')
    axes[1].set_ylabel('hand distance (m)')
    for j, name in enumerate(RIGHT_ARM):
        axes[2].plot(t_joint, joints.position[:, j], label=name)
    axes[2].set_ylabel('joint position (rad)')
    axes[2].set_xlabel('time (s)')
    axes[2].legend(ncol=4, fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m klwind_ros.pipeline',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, help='output folder (default out/main_<time>)')
    parser.add_argument('--demo', type=Path, nargs='+', default=[REPO / 'bags' / 'demo_00'],
                        help='demonstration bags to replay in stage 1 (default: demo_00)')
    parser.add_argument('--states', type=int, default=2000, help='latent states (paper: 2000)')
    parser.add_argument('--cases', nargs='+', default=['1:0.35', '2:0.35'],
                        help='closed-loop cases windings:H_ref_m (default 1:0.35 2:0.35)')
    parser.add_argument('--seconds', type=float, default=15.0,
                        help='closed-loop run per case, s (the horizon is 10 s)')
    parser.add_argument('--domain-id', type=int, help='ROS domain for the nodes '
                        '(default: a private one)')
    args = parser.parse_args(argv)
    out = args.out or Path('out') / datetime.datetime.now().strftime('main_%Y%m%d_%H%M%S')
    if out.exists() and any(out.iterdir()):
        print(f'error: {out}: exists and is not empty, not overwriting it', file=sys.stderr)
        return 2
    for demo in args.demo:
        if not (demo / 'metadata.yaml').exists():
            print(f'error: {demo}: not a bag', file=sys.stderr)
            return 2
    out.mkdir(parents=True, exist_ok=True)
    env = node_env(args.domain_id, out / 'ros_log')
    geom = load_scene(config_path('scene.yaml'))
    kin = BaxterKinematics()
    t0 = time.monotonic()
    ok = True
    rows = []
    for k, demo in enumerate(args.demo):
        name = f'recorded_{demo.name}'
        print(f'[1/3] {demo.name}: mock_baxter replays it while the recorder records '
              f'/robot/joint_states and /klwind/band (ROS domain {env["ROS_DOMAIN_ID"]}) ...',
              flush=True)
        bag = record_replay(demo, out, name, env, timeout_s=120,
                            recorder_params={'topics': [bagio.BAND_TOPIC]},
                            mock_params={'wait_for_topics': [bagio.BAND_TOPIC]})
        print(f'[2/3] {demo.name}: checking the recording against the demonstration')
        source = bagio.read_joint_states(demo, RIGHT_ARM)
        got = bagio.read_joint_states(bag, RIGHT_ARM)
        same = (len(got.position) == len(source.position)
                and np.array_equal(got.position, source.position))
        ok &= same
        print(f'[3/3] {demo.name}: GLI and hand distance of every band polygon')
        series = read_band_series(bag, geom, kin)
        plot = out / f'{demo.name}_gli_hand_distance.png'
        plot_demo(series, demo.name, plot)
        rows.append((demo.name, len(got.position), len(source.position), same, series, plot))
    print('\n| demonstration | joint states recorded | identical | band samples | GLI start '
          '-> end | winding levels reached | hand distance (m) | events |')
    print('|---|---|---|---|---|---|---|---|')
    for name, n_got, n_src, same, s, _ in rows:
        turns = int(round(s.gli[-1] - s.gli[0]))
        print(f'| {name} | {n_got} of {n_src} | {"yes" if same else "NO"} | {len(s.gli)} | '
              f'{s.gli[0]:.2f} -> {s.gli[-1]:.2f} | {turns} | {s.hand_distance_m.min():.2f}-'
              f'{s.hand_distance_m.max():.2f} | {len(s.events)} |')
    model = out / 'model.npz'
    print(f'\n[train] {len(DEMOS)} shipped demonstrations -> {model} ({args.states} states)',
          flush=True)
    from . import trainer
    code = trainer.main([*map(str, DEMOS), '-o', str(model), '--states', str(args.states)])
    if code != 0:
        return code
    results = []
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0].tolist()
    for case in args.cases:
        windings, hand_ref = int(case.split(':')[0]), float(case.split(':')[1])
        name = f'closed_loop_w{windings}_H{hand_ref:.2f}'
        print(f'[plan] {name}: planner (windings:={windings}, H_ref:={hand_ref}) in closed '
              f'loop on mock_baxter, {args.seconds:g} s ...', flush=True)
        bag = closed_loop(model, out, name, env, args.seconds, start,
                          {'windings': windings, 'H_ref': hand_ref})
        results.append(evaluate_case(bag, name, windings, hand_ref, model, geom, kin))
    from .report import plot_cases, print_cases
    print_cases(results)
    fig6, fig7 = plot_cases(results, out, geom)
    print(f'\n{time.monotonic() - t0:.1f} s in all. Not built yet: the paper\'s full grid and '
          'its robustness rows (issue 6).')
    print(f'output folder: {out}')
    print(f'  model: {model}\n  Fig. 6 style: {fig6}\n  Fig. 7 style: {fig7}')
    for row in rows:
        print(f'  replay check: {out / ("recorded_" + row[0])}, {row[5]}')
    ok &= all(r['within_limits'] for r in results)
    return 0 if ok else 1


def evaluate_case(bag: Path, name: str, windings: int, hand_ref: float, model_path: Path,
                  geom, kin) -> dict:
    """The closed-loop measures of one case, from its bag, from the planner's first command."""
    from . import model_file
    levels = model_file.load(model_path).levels
    w_ref = levels['single' if windings == 1 else 'double']
    commands = list(bagio.iter_messages(bag, ['/robot/limb/right/joint_command']))
    if not commands:
        raise RuntimeError(f'{bag}: the planner published no command')
    first = commands[0].log_time_ns
    series = read_band_series(bag, geom, kin)
    after = series.joints.log_time_ns[series.joint_rows] >= first
    gli, hand = series.gli[after], series.hand_distance_m[after]
    cmd = np.array([c.msg.position for c in commands])
    limits = kin.arm_limits('right')
    return {'name': name, 'windings_wanted': windings, 'hand_ref_m': hand_ref, 'w_ref': w_ref,
            'windings_reached': int(round(gli[-1] - gli[0])), 'gli_final': float(gli[-1]),
            'gli_error': float(abs(gli[-1] - w_ref)),
            'hand_rmse_m': float(np.sqrt(np.mean((hand - hand_ref) ** 2))),
            'events': len([e for k, e in series.events if after[k]]),
            'commands': len(cmd), 'outside_limits': int((~limits.contains(cmd)).sum()),
            'within_limits': bool(limits.contains(cmd).all()),
            't_s': series.t_s[after] - series.t_s[after][0], 'gli': gli, 'hand': hand,
            'band': series.bands[-1], 'rod_pose_row': series.joint_rows[-1],
            'joints': series.joints}


if __name__ == '__main__':
    raise SystemExit(main())
