"""The main job: the klwind_ros pipeline on the mock Baxter, on the embedded demonstrations.

  python -m klwind_ros.pipeline [--out DIR] [--states 2000] [--cases 1:0.20 2:0.20 ...]
                                [--no-robustness] [--seconds 13]

  1. record: mock_baxter replays a shipped demonstration (bags/demo_00) on /robot/joint_states
     at 1 kHz, its winding world publishes the band polygon on /klwind/band, and the recorder
     records both, each node in its own process over DDS; the recording is checked against
     the demonstration (every joint-state message, same positions, same order);
  2. train: the trainer turns the ten shipped demonstrations into the HMM free dynamics
     (K = 2000 by default) and writes model.npz;
  3. plan, the paper's grid: for each case (windings:H_ref, default w_ref at the single and
     double winding levels x H_ref 0.20, 0.35, 0.45 m), mock_baxter in servo mode with its
     winding world and the planner in closed loop from the demonstrations' start pose,
     recorded by the recorder (joint states, band polygons, commands);
  4. robustness (unless --no-robustness): 2:0.35 with joint-state noise, with 30 ms command
     latency, pushed mid-run; the held-out H_ref 0.30 m; and a demonstration set taught from
     another seed, recorded and trained here;
  5. report: per case the windings reached, the final GLI and |w_T - w_ref|, the hand-distance
     RMSE, compatibility events, commands clamped and any outside the URDF limits, and whether
     it meets the targets, in one table; GLI and hand distance over time for all cases as in
     the paper's Fig. 6, and the band and object at the end of each case as in Fig. 7.

A case that falls short of the targets is reported as such; the exit status is non-zero only
if the replay check fails or a command left the URDF limits.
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


GRID = ('1:0.20', '2:0.20', '1:0.35', '2:0.35', '1:0.45', '2:0.45')
PUSH_RAD = [0.15, 0.0, 0.0, -0.10, 0.0, 0.0, 0.0]
#: Robustness rows (condition, case, mock_baxter parameters); the row with a demonstration
#: set from another seed is made separately (it needs its own demonstrations and model).
ROBUSTNESS = (
    ('joint-state noise 5 mrad', '2:0.35', {'position_noise_rad': 0.005}),
    ('command latency 30 ms', '2:0.35', {'command_latency_s': 0.03}),
    ('held-out H_ref 0.30 m', '2:0.30', {}),
    ('pushed at 4 s (s0 +0.15, e1 -0.10 rad)', '2:0.35',
     {'push_at_s': 4.0, 'push_rad': PUSH_RAD}),
)
OTHER_SEED = 100
STEP_TOPIC = '/klwind/planner/step'
WORLD_TOPICS = ('/klwind/gli', '/klwind/hand_distance', '/klwind/events')
VELOCITY_SCALE = 0.5
TARGETS = {'gli_error': 0.15, 'hand_rmse_m': 0.03}


def parse_case(text: str) -> tuple[int, float]:
    """'windings:H_ref_m' -> (windings, H_ref); ValueError naming the text otherwise."""
    try:
        windings, hand_ref = text.split(':')
        windings, hand_ref = int(windings), float(hand_ref)
    except ValueError:
        raise ValueError(f'case {text!r}: expected windings:H_ref_m, e.g. 2:0.35') from None
    if windings not in (1, 2) or not 0.0 < hand_ref < 2.0:
        raise ValueError(f'case {text!r}: windings must be 1 or 2 and H_ref in (0, 2) m')
    return windings, hand_ref


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m klwind_ros.pipeline',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, help='output folder (default out/main_<time>)')
    parser.add_argument('--demo', type=Path, nargs='+', default=[REPO / 'bags' / 'demo_00'],
                        help='demonstration bags to replay in stage 1 (default: demo_00)')
    parser.add_argument('--states', type=int, default=2000, help='latent states (paper: 2000)')
    parser.add_argument('--cases', nargs='+', default=list(GRID),
                        help='closed-loop cases windings:H_ref_m (default: the paper\'s grid, '
                        + ' '.join(GRID) + ')')
    parser.add_argument('--robustness', action=argparse.BooleanOptionalAction, default=True,
                        help='also the robustness rows: joint noise, latency, held-out H_ref, '
                        f'a push, and demonstrations from seed {OTHER_SEED} (about 6 min)')
    parser.add_argument('--seconds', type=float, default=13.0,
                        help='closed-loop run per case, s (the horizon is 10 s)')
    parser.add_argument('--domain-id', type=int, help='ROS domain for the nodes '
                        '(default: a private one)')
    args = parser.parse_args(argv)
    try:
        cases = [(c, *parse_case(c)) for c in args.cases]
    except ValueError as exc:
        print(f'error: --cases: {exc}', file=sys.stderr)
        return 2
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
    stages = 4 + bool(args.robustness)
    ok = True
    rows = []
    for k, demo in enumerate(args.demo):
        name = f'recorded_{demo.name}'
        print(f'[1/{stages}] {demo.name}: mock_baxter replays it while the recorder records '
              f'/robot/joint_states and /klwind/band (ROS domain {env["ROS_DOMAIN_ID"]}) ...',
              flush=True)
        bag = record_replay(demo, out, name, env, timeout_s=120,
                            recorder_params={'topics': [bagio.BAND_TOPIC]},
                            mock_params={'wait_for_topics': [bagio.BAND_TOPIC]})
        source = bagio.read_joint_states(demo, RIGHT_ARM)
        got = bagio.read_joint_states(bag, RIGHT_ARM)
        same = (len(got.position) == len(source.position)
                and np.array_equal(got.position, source.position))
        ok &= same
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
    print(f'\n[2/{stages}] train: {len(DEMOS)} shipped demonstrations -> {model} '
          f'({args.states} states)', flush=True)
    from . import trainer
    code = trainer.main([*map(str, DEMOS), '-o', str(model), '--states', str(args.states)])
    if code != 0:
        return code
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0].tolist()

    def run_case(name, condition, case, model_path, mock_params=None, start_right=start):
        windings, hand_ref = parse_case(case)
        print(f'  {name}: windings:={windings} H_ref:={hand_ref} ({condition}), '
              f'{args.seconds:g} s ...', flush=True)
        bag = closed_loop(model_path, out, name, env, args.seconds, start_right,
                          {'windings': windings, 'H_ref': hand_ref,
                           'velocity_scale': VELOCITY_SCALE}, mock_params)
        result = evaluate_case(bag, name, windings, hand_ref, model_path, geom, kin)
        result['condition'] = condition
        print(f'    -> {result["windings_reached"]} windings, GLI {result["gli_final"]:.3f} '
              f'(|w_T - w_ref| {result["gli_error"]:.3f}), hand distance RMSE '
              f'{100 * result["hand_rmse_m"]:.1f} cm: {result["verdict"]}', flush=True)
        return result

    print(f'\n[3/{stages}] the paper\'s grid: planner and mock_baxter in closed loop',
          flush=True)
    results = [run_case(f'closed_loop_w{w}_H{h:.2f}', 'grid', c, model) for c, w, h in cases]
    robust = []
    if args.robustness:
        print(f'\n[4/{stages}] robustness', flush=True)
        for k, (condition, case, mock_params) in enumerate(ROBUSTNESS):
            robust.append(run_case(f'robust_{k}', condition, case, model, mock_params))
        robust.append(other_seed_case(out, args.states, env['ROS_DOMAIN_ID'], run_case))
    from .report import plot_cases, print_cases
    print(f'\n[{stages}/{stages}] report')
    print_cases(results + robust)
    fig6, fig7 = plot_cases(results, out, geom)
    figs_robust = plot_cases(robust, out, geom, 'robustness') if robust else ()
    missed = [r['name'] for r in results + robust if r['verdict'] != 'meets the targets']
    print(f'\n{time.monotonic() - t0:.1f} s in all. Targets: the intended winding count, '
          f'|w_T - w_ref| <= {TARGETS["gli_error"]}, hand distance RMSE <= '
          f'{TARGETS["hand_rmse_m"]} m, no command outside the limits. '
          + (f'Short of them: {", ".join(missed)}.' if missed else 'All cases meet them.'))
    print(f'output folder: {out}')
    print(f'  model: {model}\n  Fig. 6 style: {fig6}\n  Fig. 7 style: {fig7}')
    for fig in figs_robust:
        print(f'  robustness: {fig}')
    for row in rows:
        print(f'  replay check: {out / ("recorded_" + row[0])}, {row[5]}')
    ok &= all(r['within_limits'] for r in results + robust)
    return 0 if ok else 1


def other_seed_case(out: Path, states: int, domain_id: str, run_case) -> dict:
    """The robustness row with another demonstration set: teach and record it (as
    ``python -m klwind_ros.demos --seed OTHER_SEED`` does), train, and run 2:0.35."""
    from . import demos, trainer
    folder = out / f'demos_seed{OTHER_SEED}'
    print(f'  demonstrations from seed {OTHER_SEED} -> {folder} (about 4 min) ...', flush=True)
    code = demos.main(['--out', str(folder), '--seed', str(OTHER_SEED),
                       '--domain-id', str(domain_id)])
    if code != 0:
        raise RuntimeError(f'{folder}: making the demonstrations failed ({code})')
    bags = sorted(folder.glob('demo_*'))
    model = out / f'model_seed{OTHER_SEED}.npz'
    code = trainer.main([*map(str, bags), '-o', str(model), '--states', str(states)])
    if code != 0:
        raise RuntimeError(f'{model}: training failed ({code})')
    start = bagio.read_joint_states(bags[0], RIGHT_ARM).position[0].tolist()
    return run_case(f'robust_{len(ROBUSTNESS)}', f'demonstrations from seed {OTHER_SEED}',
                    '2:0.35', model, start_right=start)


def evaluate_case(bag: Path, name: str, windings: int, hand_ref: float, model_path: Path,
                  geom, kin) -> dict:
    """The closed-loop measures of one case, from its bag, from the planner's first command."""
    from . import model_file
    from .core.simulation import windings_at
    model = model_file.load(model_path)
    levels = model.levels
    w_ref = levels['single' if windings == 1 else 'double']
    commands = list(bagio.iter_messages(bag, ['/robot/limb/right/joint_command']))
    if not commands:
        raise RuntimeError(f'{bag}: the planner published no command')
    # The planner's tick 0: from its step counter (it publishes t + 1 after the command of
    # tick t), since the recorder may match the command topic a few messages late.
    rate_hz = float(model.header['rate_hz'])
    steps = list(bagio.iter_messages(bag, [STEP_TOPIC]))
    first = commands[0].log_time_ns
    if steps:
        first = min(first, min(s.log_time_ns - int((s.msg.data - 1) * 1e9 / rate_hz)
                               for s in steps[:50]))
    series = read_band_series(bag, geom, kin, skip_unpaired=True)
    after = series.joints.log_time_ns[series.joint_rows] >= first
    t_s, gli, hand = series.t_s[after], series.gli[after], series.hand_distance_m[after]
    hand_t_s = t_s
    events = len([e for k, e in series.events if after[k]])
    truth = {topic: [m for m in bagio.iter_messages(bag, [topic]) if m.log_time_ns >= first]
             for topic in WORLD_TOPICS}
    if truth['/klwind/gli'] and truth['/klwind/hand_distance']:
        # The winding world's own measures: the recorded joint states carry the sensor
        # noise of the noise row, and a GLI recomputed from them would too.
        gli = np.array([m.msg.data for m in truth['/klwind/gli']])
        t_s = np.array([m.log_time_ns for m in truth['/klwind/gli']]) * 1e-9
        hand = np.array([m.msg.data for m in truth['/klwind/hand_distance']])
        hand_t_s = np.array([m.log_time_ns for m in truth['/klwind/hand_distance']]) * 1e-9
        events = len(truth['/klwind/events'])
    cmd = np.array([c.msg.position for c in commands])
    limits = kin.arm_limits('right')
    step = limits.velocity * VELOCITY_SCALE / rate_hz
    clamped = int(np.any(np.abs(np.diff(cmd, axis=0)) >= step * (1 - 1e-6), axis=1).sum())
    windings_reached = windings_at(gli[-1], levels)
    rmse = float(np.sqrt(np.mean((hand - hand_ref) ** 2)))
    short = [f'{windings_reached} windings'] if windings_reached != windings else []
    if abs(gli[-1] - w_ref) > TARGETS['gli_error']:
        short.append(f'|w_T - w_ref| {abs(gli[-1] - w_ref):.3f}')
    if rmse > TARGETS['hand_rmse_m']:
        short.append(f'RMSE {100 * rmse:.1f} cm')
    if not limits.contains(cmd).all():
        short.append('commands outside the limits')
    return {'name': name, 'windings_wanted': windings, 'hand_ref_m': hand_ref, 'w_ref': w_ref,
            'windings_reached': windings_reached, 'gli_final': float(gli[-1]),
            'gli_error': float(abs(gli[-1] - w_ref)), 'hand_rmse_m': rmse,
            'clamped': clamped,
            'verdict': 'short: ' + ', '.join(short) if short else 'meets the targets',
            'events': events,
            'commands': len(cmd), 'outside_limits': int((~limits.contains(cmd)).sum()),
            'within_limits': bool(limits.contains(cmd).all()),
            't_s': t_s - t_s[0], 'gli': gli, 'hand': hand,
            'hand_t_s': hand_t_s - t_s[0],
            'band': series.bands[-1], 'rod_pose_row': series.joint_rows[-1],
            'joints': series.joints}


if __name__ == '__main__':
    raise SystemExit(main())
