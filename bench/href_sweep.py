"""H_ref sweep: the final hand distance against H_ref, every 0.01 m over the range the model
can reach, for the KL policy and the replay baselines (issue 11).

  .venv/bin/python bench/href_sweep.py [MODEL.npz] [--step 0.01] [--workers 2]
      [--png href_sweep.png] [--json out.json] [--set filter_sd_rad=0.02 ...]
      [--controllers kl ...] [--seconds ONCE TWICE]

Core closed loop (the planner's controller, the mock's arm, the band world of the model's
profile: for a kinematic model the winding world, 13 s from the demonstrations' start; for a
physics model its physics world at the resolution its header carries, from the first pose of
its first training bag, with the profile's planner settings, as ``simulate --model`` runs it;
``--seconds`` overrides the profile's case lengths) for one and two windings at each H_ref.
Per controller and winding count: how many H_ref end with the intended count, and the
hand-distance RMSE (the issue's target: <= 1.5 cm at every H_ref in range), and from the first
tick within 1 cm of H_ref (after the approach), the approach's duration beside the shortest
the joints' velocity limits allow (:func:`fastest_approach_s`). The figure plots the median
hand distance of the last 3 s against H_ref, with the diagonal.

For reference, the teacher: each demonstration's own hand-distance RMSE over the same case
length (its last sample held) against the hand distance it wound at (median of its last 3 s),
on the same measure as the runs'. A demonstration that starts far from where it winds misses 1.5 cm
by its own approach, and the KL policy follows the demonstrations' dynamics by design.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

#: 'kl-no-shift' is the planner with hand_shift_max_m 0: the paper's command rule, which
#: ends where a demonstration did (the staircase this bench was made to show)
KINDS = ('kl', 'kl-no-shift', 'replay', 'replay-closed-loop')
_STATE = {}


def model_bags(model) -> list[Path]:
    """The model's training bags where they still are (else the shipped kinematic set)."""
    from klwind_ros.data.default_model import shipped_bags
    bags = [Path(d['bag']) for d in model.header.get('data', [])]
    return bags if bags and all(b.exists() for b in bags) else shipped_bags()


def _setup(path: str | None):
    if 'model' not in _STATE:
        from klwind_ros.core.band.scene import scene_from_dict
        from klwind_ros.data import model_file
        from klwind_ros.data.default_model import default_model
        from klwind_ros.data.training_data import demo_tracks
        model = (model_file.load(path) if path else default_model(log=lambda line: None)[0])
        _STATE['model'] = model
        _STATE['demos'] = demo_tracks(model_bags(model), float(model.header['rate_hz']),
                                      scene_from_dict(model.header['scene']))
    return _STATE['model'], _STATE['demos']


def start_pose(model) -> np.ndarray | None:
    """Where a run starts: the physics model's first training bag's first pose (None: the
    demonstrations' start in config/poses.yaml)."""
    if model.profile.physics is None:
        return None
    if 'start' not in _STATE:              # a bag read once a process, not once a run
        from klwind_ros.simulate import bag_start
        _STATE['start'] = bag_start(model_bags(model)[0])
    return _STATE['start']


def run_one(args) -> dict:
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.simulation import run_model
    path, kind, windings, hand_ref, settings, seconds = args
    model, demos = _setup(path)
    profile = model.profile
    if kind == 'kl-no-shift':
        settings = dict(settings, hand_shift_max_m=0.0)
    config = PlannerConfig(**{**profile.planner, 'windings': windings, 'H_ref': hand_ref,
                              **settings}).scaled_to(float(model.header['rate_hz']))
    seconds = profile.case_seconds(windings) if seconds is None else seconds[windings - 1]
    run, _ = run_model(model, config, seconds, profile.world, start_right=start_pose(model),
                       physics=profile.physics, controller=kind.replace('-no-shift', ''),
                       demos=demos)
    hand = np.asarray(run.hand_m)
    tail = hand[-int(3.0 * float(model.header['rate_hz'])):]
    # the approach: until the hand first comes within 1 cm of H_ref; never: the last sample's
    # error stands for the RMSE after it
    k = run.approach_tick(hand_ref)
    after = run.hand_rmse_after_approach_m(hand_ref)
    return {'controller': kind, 'windings': windings, 'H_ref_m': hand_ref,
            'reached': int(run.windings(model.levels)), 'hand_rmse_m': float(run.hand_rmse_m(
                hand_ref)), 'final_hand_m': float(np.median(tail)),
            'approach_s': float(run.t_s[k]) if k is not None else float('nan'),
            'rmse_after_approach_m': after if after is not None else float(
                abs(hand[-1] - hand_ref)),
            'gli_final': float(run.gli[-1]), 'tension_median_n': float(np.nanmedian(
                run.tension_n)) if np.isfinite(run.tension_n).any() else None,
            'events': sorted({e for _, e in run.events})}


def fastest_approach_s(hand_refs, velocity_scale: float, start=None) -> np.ndarray:
    """The shortest approach the velocity limits allow, s, per H_ref: the hand distance to
    cover from the start pose (``start``, default config/poses.yaml's, the runs' start) to
    within 1 cm of H_ref, at the largest rate the right arm's joints give at the start,
    sum_i |dH/dq_i| v_i (the joint speeds ``velocity_scale`` x the URDF's; first order: the
    Jacobian of the start)."""
    from klwind_ros.core.robot.kinematics import BaxterKinematics
    from klwind_ros.files import load_poses
    kin = BaxterKinematics()
    poses = load_poses()
    q0 = np.asarray(poses['start_right'] if start is None else start, float)
    left = np.asarray(poses['left_hold'], float)
    h0 = kin.hand_distance(q0, left)
    step = 1e-6
    grad = np.array([(kin.hand_distance(q0 + step * e, left)
                      - kin.hand_distance(q0 - step * e, left)) / (2 * step)
                     for e in np.eye(7)])
    rate = float(np.abs(grad) @ (kin.arm_limits('right').velocity * velocity_scale))
    return np.maximum(np.abs(np.asarray(hand_refs, float) - h0) - 0.01, 0.0) / rate


def teacher_reference(demos, rate_hz: float, seconds: float = 13.0) -> list[dict]:
    """Each demonstration's hand-distance RMSE over ``seconds`` (its last sample held; over
    all of it if longer) against the hand distance it ends at, and when it first comes within
    1 cm of it."""
    rows = []
    n = int(round(seconds * rate_hz))
    for demo in demos:
        hand = np.asarray(demo.hand_distance_m, dtype=float)
        # a demonstration longer than the case counts whole (the physics twice-wound ones)
        hand = np.r_[hand, np.full(max(n - len(hand), 0), hand[-1])][:max(n, len(hand))]
        end = float(np.median(hand[-int(3.0 * rate_hz):]))
        near = np.flatnonzero(np.abs(hand - end) <= 0.01)
        rows.append({'start_m': float(hand[0]), 'end_m': end,
                     'rmse_m': float(np.sqrt(np.mean((hand - end) ** 2))),
                     'approach_s': float(near[0] / rate_hz)})
    return rows


def plot(results: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    for ax, windings in zip(axes, (1, 2)):
        for kind, marker in zip(KINDS, 'oxs^'):
            rows = [r for r in results if r['controller'] == kind and r['windings'] == windings]
            if not rows:
                continue
            line, = ax.plot([r['H_ref_m'] for r in rows], [r['final_hand_m'] for r in rows],
                            marker=marker, ms=4, lw=1, label=kind)
            missed = [r for r in rows if r['reached'] != windings]
            if missed:              # the count missed: circled in red
                ax.plot([r['H_ref_m'] for r in missed], [r['final_hand_m'] for r in missed],
                        'o', ms=10, mfc='none', mec='red', mew=1.2)
        refs = [r['H_ref_m'] for r in results]
        ax.plot([min(refs), max(refs)], [min(refs), max(refs)], 'k--', lw=0.8, label='H = H_ref')
        ax.set_title(f'{windings} winding{"s" if windings > 1 else ""} (red ring: count '
                     'missed)')
        ax.set_xlabel('H_ref (m)')
        ax.grid(alpha=0.3)
    axes[0].set_ylabel('hand distance, median of the last 3 s (m)')
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('model', nargs='?', help='model file (default: the default model)')
    parser.add_argument('--step', type=float, default=0.01, help='H_ref step, m')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--png', type=Path, default=Path('href_sweep.png'))
    parser.add_argument('--json', type=Path)
    parser.add_argument('--controllers', nargs='+', default=list(KINDS), choices=KINDS)
    parser.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                        help='planner settings beside the defaults, e.g. filter_sd_rad=0.02')
    parser.add_argument('--seconds', type=float, nargs=2, metavar=('ONCE', 'TWICE'),
                        help='run lengths, s (default: the model profile\'s case lengths)')
    args = parser.parse_args()
    from klwind_ros.data.cli import parse_settings
    settings = parse_settings(args.set)
    model, demos = _setup(args.model)
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.control.controller import Controller
    lo, hi = Controller(model, PlannerConfig(windings=2)).hand_range_m
    refs = np.round(np.arange(np.ceil(lo / args.step) * args.step, hi + 1e-9, args.step), 3)
    kinds = [k for k in KINDS if k in args.controllers]
    jobs = [(args.model, kind, w, float(h), settings, args.seconds) for kind in kinds
            for w in (1, 2) for h in refs]
    print(f'H_ref {refs[0]:.2f} to {refs[-1]:.2f} m (the model reaches [{lo:.3f}, {hi:.3f}] m), '
          f'{len(jobs)} runs; settings {settings or "defaults"}', flush=True)
    t0 = time.monotonic()
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run_one, jobs))
    print(f'{time.monotonic() - t0:.0f} s\n')
    print('| controller | windings | H_ref with the intended count | RMSE <= 1.5 cm | RMSE '
          'median / worst (cm) | worst H_ref | final error median / worst (cm) | final '
          'within 1 cm | approach median / worst (s) | the fastest the velocity limits allow '
          'median / worst (s) | RMSE after the approach median / worst (cm) |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    fastest = dict(zip(refs.tolist(), fastest_approach_s(
        refs, PlannerConfig(**{**model.profile.planner, **settings}).velocity_scale,
        start_pose(model)).tolist()))
    for kind in kinds:
        for w in (1, 2):
            rows = [r for r in results if r['controller'] == kind and r['windings'] == w]
            rmse = np.array([r['hand_rmse_m'] for r in rows]) * 100
            final = np.array([abs(r['final_hand_m'] - r['H_ref_m']) for r in rows]) * 100
            approach = np.array([r['approach_s'] for r in rows])
            least = np.array([fastest[r['H_ref_m']] for r in rows])
            after = np.array([r['rmse_after_approach_m'] for r in rows]) * 100
            worst = rows[int(np.argmax(rmse))]
            print(f'| {kind} | {w} | {sum(r["reached"] == w for r in rows)} of {len(rows)} | '
                  f'{int(np.sum(rmse <= 1.5))} of {len(rows)} | {np.median(rmse):.1f} / '
                  f'{rmse.max():.1f} | {worst["H_ref_m"]:.2f} m (ends at '
                  f'{worst["final_hand_m"]:.3f}) | {np.median(final):.1f} / {final.max():.1f} | '
                  f'{int(np.sum(final <= 1.0))} of {len(rows)} | '
                  f'{np.nanmedian(approach):.1f} / {np.nanmax(approach):.1f}'
                  f'{"" if np.all(np.isfinite(approach)) else " (some never)"} | '
                  f'{np.median(least):.2f} / {least.max():.2f} | '
                  f'{np.median(after):.1f} / {after.max():.1f} |')
    rate_hz = float(model.header['rate_hz'])
    teacher = teacher_reference(demos, rate_hz, model.profile.case_seconds(1)
                                if args.seconds is None else args.seconds[0])
    print('\nThe teacher, for reference: each demonstration over the case length (its last '
          'sample held) against the hand distance it winds at\n')
    print('| start (m) | winds at (m) | RMSE (cm) | within 1 cm after (s) |')
    print('|---|---|---|---|')
    for row in sorted(teacher, key=lambda r: r['end_m']):
        print(f'| {row["start_m"]:.3f} | {row["end_m"]:.3f} | {100 * row["rmse_m"]:.1f} | '
              f'{row["approach_s"]:.1f} |')
    met = sum(r['rmse_m'] <= 0.015 for r in teacher)
    print(f'\n{met} of {len(teacher)} demonstrations meet RMSE <= 1.5 cm on their own.')
    plot(results, args.png)
    print(f'\nfigure: {args.png}')
    if args.json:
        args.json.write_text(json.dumps({'runs': results, 'teacher': teacher}, indent=1)
                             + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
