"""trainer: demonstration bags -> HMM free dynamics (model .npz), and model summaries.

  ros2 run klwind_ros trainer BAG [BAG ...] -o model.npz [--states 2000] [--force] ...
  ros2 run klwind_ros trainer --inspect model.npz [--plot states.png]

Steps: read each bag (directory or .mcap) and check it; resample the right arm's positions
and velocities to ``--rate-hz`` (14-dim observations) with the GLI and hand distance of every
sample; initialise a sparse Gaussian HMM (k-means, temporal succession, nearest neighbours);
run EM, printing iteration, log-likelihood and time; prune states that are never visited or
cannot be reached; compute each state's expected GLI and hand distance from the posteriors;
measure the GLI levels of one and two windings; write the model file atomically. No ROS
needed (usable as ``python -m klwind_ros.trainer``).
"""
from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from . import __version__, bagio, model_file
from .core.hmm import prune, reachable
from .core.hmm_init import init_from_sequences
from .core.joints import RIGHT_ARM
from .core.kinematics import BaxterKinematics
from .core.scene import load_scene
from .nodeutil import config_path
from .training_data import load_demo, winding_levels

MIN_OCCUPANCY = 1e-3


def state_features(hmm, X, lengths, gli, hand):
    """Expected samples, GLI and hand distance per state, from the posteriors of each
    sequence in turn (all posteriors at once are N x K: 1.6 GB at 1 kHz)."""
    k = hmm.means_.shape[0]
    occupancy, gli_sum, hand_sum = np.zeros(k), np.zeros(k), np.zeros(k)
    start = 0
    for n in lengths:
        gamma = hmm.posteriors(X[start:start + n])
        occupancy += gamma.sum(axis=0)
        gli_sum += gamma.T @ gli[start:start + n]
        hand_sum += gamma.T @ hand[start:start + n]
        start += n
    safe = np.maximum(occupancy, 1e-300)
    return occupancy, gli_sum / safe, hand_sum / safe


def _versions() -> dict:
    out = {'klwind_ros': __version__}
    for dist in ('numpy', 'scipy', 'pin', 'rosbags'):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


def train(args) -> model_file.TrainedModel:
    geom = load_scene(args.scene or config_path('scene.yaml'))
    kin = BaxterKinematics()
    t0 = time.monotonic()
    demos = []
    for bag in args.bags:
        demo = load_demo(bag, args.rate_hz, geom, kin)
        if demo.gli is None:
            raise bagio.BagError(f'{bag}: no {bagio.BAND_TOPIC} band polygons: the model needs '
                                 'the GLI of every sample')
        demos.append(demo)
        print(f'  {bag}: {len(demo.t_s)} samples at {args.rate_hz:g} Hz '
              f'({demo.t_s[-1]:.1f} s), velocities from {demo.velocity_source}, GLI '
              f'{demo.gli[0]:.2f} -> {demo.gli[-1]:.2f}', flush=True)
    X = np.vstack([d.observations for d in demos])
    lengths = [len(d.t_s) for d in demos]
    gli = np.concatenate([d.gli for d in demos])
    hand = np.concatenate([d.hand_distance_m for d in demos])
    if args.states > len(X):
        raise ValueError(f'--states {args.states} is more than the {len(X)} samples')
    print(f'[2/4] initialising {args.states} states on {len(X)} samples (14-dim)', flush=True)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')           # k-means: empty clusters are dropped
        # the GLI forms the states (it is no emission): see init_from_sequences
        floor = np.repeat([args.min_std_position ** 2, args.min_std_velocity ** 2], 7)
        hmm = init_from_sequences(X, lengths, args.states, seed=args.seed,
                                  covariance_type=args.covariance, context=gli,
                                  variance_floor=floor)
    print(f'      {hmm.means_.shape[0]} states, {hmm.transmat_.nnz} transitions', flush=True)
    print(f'[3/4] EM, at most {args.iterations} iterations', flush=True)
    hmm.n_iter, hmm.tol = args.iterations, args.tol
    hmm.fit(X, lengths, progress=lambda i, ll, s: print(
        f'      iteration {i:3d}: log-likelihood {ll:14.1f}  {s:6.2f} s', flush=True))
    print('[4/4] pruning, per-state GLI and hand distance, winding levels', flush=True)
    history, seconds = list(hmm.monitor_.history), list(hmm.monitor_.seconds)
    occupancy, _, _ = state_features(hmm, X, lengths, gli, hand)
    keep = (occupancy >= MIN_OCCUPANCY) & reachable(hmm)
    pruned = int((~keep).sum())
    if pruned:
        hmm = prune(hmm, keep)
    occupancy, state_gli, state_hand = state_features(hmm, X, lengths, gli, hand)
    levels = winding_levels(demos)
    limits = kin.arm_limits('right')
    header = {
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'parameters': {'states_requested': args.states, 'rate_hz': args.rate_hz,
                       'iterations': args.iterations, 'tol': args.tol, 'seed': args.seed,
                       'covariance_type': args.covariance,
                       'min_std_position_rad': args.min_std_position,
                       'min_std_velocity_rad_s': args.min_std_velocity},
        'versions': _versions(),
        'data': [{'bag': str(d.path), 'sha256': d.sha256, 'samples': len(d.t_s)}
                 for d in demos],
        'observations': ([f'{n} position (rad)' for n in RIGHT_ARM]
                         + [f'{n} velocity (rad/s)' for n in RIGHT_ARM]),
        'joint_names': list(RIGHT_ARM), 'rate_hz': args.rate_hz,
        'limits': {'lower': limits.lower.tolist(), 'upper': limits.upper.tolist(),
                   'velocity': limits.velocity.tolist()},
        'scene': geom.to_dict(), 'gli_levels': levels,
        'training': {'log_likelihood': history, 'iteration_seconds': seconds,
                     'seconds': time.monotonic() - t0, 'states_pruned': pruned},
        'hand_distance_range_m': [float(hand.min()), float(hand.max())],
    }
    return model_file.TrainedModel(hmm, state_gli, state_hand, occupancy, header)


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
    print(f'  GLI levels: hooked {lv["hooked"]:.3f}, one winding {lv["single"]:.3f}, two '
          f'windings {lv["double"]:.3f}')
    print(f'  per-state GLI {model.state_gli.min():.3f} .. {model.state_gli.max():.3f}, hand '
          f'distance {model.state_hand_distance_m.min():.3f} .. '
          f'{model.state_hand_distance_m.max():.3f} m')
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
    parser = argparse.ArgumentParser(prog='trainer', description=__doc__.split('\n\n')[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bags', nargs='*', type=Path, help='demonstration bags (dirs or .mcap)')
    parser.add_argument('-o', '--output', type=Path, help='model file to write (.npz)')
    parser.add_argument('--states', type=int, default=2000, help='latent states (paper: 2000)')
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
    parser.add_argument('--force', action='store_true', help='replace an existing model file')
    parser.add_argument('--inspect', type=Path, metavar='MODEL', help='summarise a model')
    parser.add_argument('--plot', type=Path, help='with --inspect: write a PNG of the states')
    args = parser.parse_args(argv)
    try:
        if args.inspect:
            inspect(args.inspect, args.plot)
            return 0
        if not args.bags or args.output is None:
            parser.error('give demonstration bags and -o MODEL.npz (or --inspect MODEL)')
        if args.output.suffix != '.npz':
            raise ValueError(f'{args.output}: the model file must end in .npz')
        if args.output.exists() and not args.force:
            raise FileExistsError(f'{args.output}: exists already (use --force to replace it)')
        if args.states < 2 or args.rate_hz <= 0 or args.iterations < 1:
            raise ValueError('--states must be >= 2, --rate-hz > 0, --iterations >= 1')
        print(f'[1/4] reading {len(args.bags)} bags', flush=True)
        model = train(args)
        model_file.save(model, args.output, force=args.force)
        print(f'model: {args.output} ({model.n_states} states, GLI levels '
              f'{model.levels["single"]:.2f} / {model.levels["double"]:.2f}, '
              f'{model.header["training"]["seconds"]:.1f} s)')
    except (bagio.BagError, ValueError, FileExistsError, OSError, FloatingPointError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
