"""trainer: demonstration bags -> HMM free dynamics (model .npz), and model summaries.

  ros2 run klwind_ros trainer BAG [BAG ...] -o model.npz [--states 2000] [--force] ...
  ros2 run klwind_ros trainer --inspect model.npz [--plot states.png]

Steps (:func:`klwind_ros.data.training.train`, the library the main job calls too): read
each bag (directory or .mcap) and check it; resample the right arm's positions and velocities
to ``--rate-hz`` (14-dim observations) with the GLI and hand distance of every sample;
initialise a sparse Gaussian HMM (k-means, temporal succession, nearest neighbours); run EM,
printing iteration, log-likelihood and time; prune states that are never visited or cannot be
reached; compute each state's expected GLI and hand distance from the posteriors; measure the
GLI levels of one and two windings; write the model file atomically. No ROS needed (usable
as ``python -m klwind_ros.trainer``).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .core.band.levels import levels_text
from .data import bagio, model_file
from .data.cli import OneLineParser
from .data.training import TrainerConfig, train


def inspect(path: Path, plot: Path | None) -> None:
    model = model_file.load(path)
    h = model.header
    hmm = model.hmm
    lv = model.levels
    print(f'{path}: {h["format"]} version {h["version"]}, created {h["created"]}')
    print(f'  states {model.n_states} ({h["training"]["states_pruned"]} pruned), transitions '
          f'{hmm.transmat_.nnz} ({hmm.transmat_.nnz / model.n_states:.1f} a state), '
          f'{h["covariance_type"]} covariances, {h["rate_hz"]:g} Hz')
    print(f'  observations: {", ".join(h["observations"][:2])} ... (14)')
    print(f'  GLI levels: {levels_text(lv)}')
    print(f'  per-state GLI {model.state_gli.min():.3f} .. {model.state_gli.max():.3f}, hand '
          f'distance {model.state_hand_distance_m.min():.3f} .. '
          f'{model.state_hand_distance_m.max():.3f} m')
    profile = model.profile
    print(f'  world profile: {profile.note or profile.name} (world {profile.world}'
          + (f', object {profile.physics.object_shape}, {profile.physics.nodes} band nodes'
             if profile.physics else '') + '); planner settings: '
          + (', '.join(f'{k} {v}' for k, v in sorted(profile.planner.items())) or 'the defaults'))
    print(f'  trained on {len(h["data"])} bags, {sum(d["samples"] for d in h["data"])} samples, '
          f'in {h["training"]["seconds"]:.1f} s; versions {h["versions"]}')
    if plot is not None:
        plot_states(model, plot)
        print(f'  plot: {plot}')


def plot_states(model: model_file.TrainedModel, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    means = model.hmm.means_
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    sc = axes[0].scatter(means[:, 4], means[:, 5], c=model.state_gli, s=6, cmap='viridis')
    axes[0].set_xlabel('right_w0 mean (rad)')
    axes[0].set_ylabel('right_w1 mean (rad)')
    axes[0].set_title('state means in joint space, coloured by GLI')
    fig.colorbar(sc, ax=axes[0], label='GLI')
    axes[1].scatter(model.state_hand_distance_m, model.state_gli, s=6)
    for name, value in model.levels.items():
        if isinstance(value, float):
            axes[1].axhline(value, ls='--', lw=0.8, color='gray')
            axes[1].text(axes[1].get_xlim()[0], value, f' {name}', va='bottom', fontsize=8)
    axes[1].set_xlabel('expected hand distance (m)')
    axes[1].set_ylabel('expected GLI')
    axes[1].set_title('per-state features')
    axes[2].hist(model.state_occupancy, bins=50)
    axes[2].set_xlabel('expected samples in the training data')
    axes[2].set_title('state occupancy')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if '--ros-args' in argv:                      # as started by `ros2 run`
        argv = argv[:argv.index('--ros-args')]
    parser = OneLineParser(prog='trainer', description=__doc__.split('\n\n')[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bags', nargs='*', type=Path, help='demonstration bags (dirs or .mcap)')
    parser.add_argument('-o', '--output', type=Path, help='model file to write (.npz)')
    parser.add_argument('--states', type=int, default=None,
                        help='latent states (default: the world profile\'s, config/'
                        'profiles.yaml: the paper\'s 2000 for the kinematic demonstrations and '
                        'a real robot\'s, 6000 for the physics ones)')
    parser.add_argument('--rate-hz', type=float, default=100.0, help='model rate, Hz')
    parser.add_argument('--iterations', type=int, default=20, help='most EM iterations')
    parser.add_argument('--tol', type=float, default=10.0,
                        help='stop when an iteration gains less log-likelihood than this')
    parser.add_argument('--covariance', choices=('diag', 'full'), default='diag')
    parser.add_argument('--seed', type=int, default=0, help='seed of the initialisation')
    parser.add_argument('--min-std-position', type=float, default=0.005,
                        help='least standard deviation of a state\'s joint positions, rad: '
                        'the tracking and sensing noise to expect on the robot')
    parser.add_argument('--min-std-velocity', type=float, default=0.1,
                        help='least standard deviation of a state\'s joint velocities, rad/s')
    parser.add_argument('--scene', type=Path, help='scene YAML (default config/scene.yaml)')
    parser.add_argument('--interpolate', type=int, default=0, metavar='N',
                        help='add N blends of each pair of demonstrations neighbouring in hand '
                        'distance, each checked in the winding world (0: none; 2 puts states '
                        'between the branches: docs/findings.md, blends)')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                        help='processes that read the bags (default: one per core; the model '
                        'is the same with any number)')
    parser.add_argument('--force', action='store_true', help='replace an existing model file')
    parser.add_argument('--inspect', type=Path, metavar='MODEL', help='summarise a model')
    parser.add_argument('--plot', type=Path, help='with --inspect: write a PNG of the states')
    args = parser.parse_args(argv)
    if args.plot is not None and args.inspect is None:
        parser.error('--plot goes with --inspect MODEL')
    try:
        if args.inspect:
            inspect(args.inspect, args.plot)
            return 0
        if not args.bags or args.output is None:
            parser.error('give demonstration bags and -o MODEL.npz (or --inspect MODEL)')
        model_file.check_writable(args.output, args.force)      # before, not after, training
        if args.states is None:
            from .data.profiles import profile_for_bags
            profile = profile_for_bags(args.bags)[0]
            args.states = profile.states
            print(f'      {profile.name} demonstrations: {args.states} states (their world '
                  'profile\'s; --states gives another)', flush=True)
        config = TrainerConfig(states=args.states, rate_hz=args.rate_hz,
                               iterations=args.iterations, tol=args.tol,
                               covariance=args.covariance, seed=args.seed,
                               min_std_position=args.min_std_position,
                               min_std_velocity=args.min_std_velocity, scene=args.scene,
                               interpolate=args.interpolate)
        if args.workers < 1:
            raise ValueError(f'--workers {args.workers}: at least 1')
        print(f'[1/4] reading {len(args.bags)} bags', flush=True)
        model = train(args.bags, config, log=lambda line: print(line, flush=True),
                      workers=args.workers)
        model_file.save(model, args.output, force=args.force)
        print(f'model: {args.output} ({model.n_states} states, GLI levels '
              f'{levels_text(model.levels)}, {model.header["training"]["seconds"]:.1f} s)')
    except (bagio.BagError, ValueError, FileExistsError, OSError, FloatingPointError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
