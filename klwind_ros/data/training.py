"""Training the free dynamics: demonstration bags -> a trained model (the library behind the
trainer command and the main job).

Steps: read each bag and check it; resample the right arm's positions and velocities to the
model rate (14-dim observations) with the GLI and hand distance of every sample; initialise a
sparse Gaussian HMM (k-means, temporal succession, nearest neighbours); run EM; prune states
that are never visited or cannot be reached; compute each state's expected GLI and hand
distance from the posteriors; measure the GLI levels of one and two windings.
"""
from __future__ import annotations

import dataclasses
import datetime
import importlib.metadata
import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..core.band.scene import load_scene
from ..core.learning.hmm import prune, reachable
from ..core.learning.hmm_init import init_from_sequences
from ..core.robot.joints import RIGHT_ARM
from ..core.robot.kinematics import BaxterKinematics
from . import bagio, model_file
from ..files import config_path
from .profiles import HEADER_KEY as PROFILE_KEY
from .profiles import DEFAULT_PROFILE, profile_for_bags, world_profile
from .training_data import load_demo, winding_levels


@dataclass(frozen=True)
class TrainerConfig:
    """Training settings (the trainer's flags; defaults are the paper's where it gives them).

    states : latent states requested (paper: 2000).
    rate_hz : model rate, Hz.
    iterations, tol : most EM iterations; stop when one gains less log-likelihood than tol.
    covariance : 'diag' or 'full'.
    seed : seed of the initialisation.
    min_std_position, min_std_velocity : variance floors, rad and rad/s (the demonstrations
        hold still to the last bit; without floors a servo's first correction looks
        impossible to the filter).
    scene : scene YAML (None: config/scene.yaml).
    interpolate : blends per pair of neighbouring demonstrations added to the data
        (:mod:`klwind_ros.data.interpolation`; 0: none): states between the branches, so
        the planner can end between the demonstrated hand distances.
    """

    states: int = 2000
    rate_hz: float = 100.0
    iterations: int = 20
    tol: float = 10.0
    covariance: str = 'diag'
    seed: int = 0
    min_std_position: float = 0.005
    min_std_velocity: float = 0.1
    scene: Path | None = None
    interpolate: int = 0

    def __post_init__(self) -> None:
        def finite_positive(name):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'--{name.replace("_", "-")} must be a finite number > 0, '
                                 f'got {value}')
        if self.states < 2 or self.iterations < 1:
            raise ValueError('--states must be >= 2 and --iterations >= 1')
        if not isinstance(self.interpolate, int) or not 0 <= self.interpolate <= 9:
            raise ValueError(f'--interpolate must be an integer in 0..9, got {self.interpolate}')
        for name in ('rate_hz', 'min_std_position', 'min_std_velocity'):
            finite_positive(name)
        if not math.isfinite(self.tol):
            raise ValueError(f'--tol must be finite, got {self.tol}')
        if self.covariance not in ('diag', 'full'):
            raise ValueError(f"--covariance must be 'diag' or 'full', got {self.covariance!r}")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d['scene'] = None if self.scene is None else str(self.scene)
        return d


MIN_OCCUPANCY = 1e-3


def state_features(hmm, X, lengths, gli, hand):
    """Expected samples, GLI and hand distance per state, from the posteriors of each
    sequence in turn (all posteriors at once are N x K floats: too much at 1 kHz: 1.6 GB,
    docs/findings.md)."""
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


def load_demos(bags, rate_hz: float, geom, kin: BaxterKinematics, workers: int = 1) -> list:
    """:func:`load_demo` of each bag, in order; with ``workers`` > 1 over that many spawned
    processes (reading and deserialising the bags is most of a 100 Hz training: about 9 of
    15 s for the ten shipped ones, docs/performance.md). Spawned, not forked: a caller may run
    DDS threads. The first bag that fails raises, as one after the other."""
    bags = list(bags)
    workers = min(int(workers), len(bags))
    if workers < 2:
        return [load_demo(bag, rate_hz, geom, kin) for bag in bags]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from itertools import repeat
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as pool:
        return list(pool.map(load_demo, bags, repeat(rate_hz), repeat(geom)))


def train(bags, config: TrainerConfig = TrainerConfig(), log=print,
          workers: int = 1) -> model_file.TrainedModel:
    """Demonstration bags -> the HMM free dynamics and its per-state features.

    Parameters
    ----------
    bags : demonstration bags (directories or .mcap files), each with band polygons.
    config : the training settings.
    log : called with each progress line (``print`` by default; a no-op silences it).
    workers : processes that read the bags (:func:`load_demos`; the model is the same; more
        than 1 needs the calling script's ``if __name__ == '__main__'`` guard, as any
        spawned pool does).

    Raises
    ------
    BagError, ValueError
        Naming the bag or setting that cannot be used.
    """
    bags = list(bags)
    # the world the bags were made in (refusing two), whose profile the model carries
    profile, physics, source = profile_for_bags(bags)
    geom = load_scene(config.scene or config_path('scene.yaml'))
    kin = BaxterKinematics()
    t0 = time.monotonic()
    demos = []
    for bag, demo in zip(bags, load_demos(bags, config.rate_hz, geom, kin, workers)):
        if demo.gli is None:
            raise bagio.BagError(f'{bag}: no {bagio.BAND_TOPIC} band polygons: the model needs '
                                 'the GLI of every sample')
        demos.append(demo)
        log(f'  {bag}: {len(demo.t_s)} samples at {config.rate_hz:g} Hz '
            f'({demo.t_s[-1]:.1f} s), velocities from {demo.velocity_source}, GLI '
            f'{demo.gli[0]:.2f} -> {demo.gli[-1]:.2f}'
            + (f'; {demo.unpaired_polygons} band polygons without a joint state left out'
               if demo.unpaired_polygons else ''))
    levels = winding_levels(demos)             # measured on the recorded ones only
    if config.interpolate:
        from ..files import load_poses
        from .interpolation import interpolate
        blends = interpolate(demos, config.interpolate, levels, geom, kin,
                             np.asarray(load_poses()['left_hold'], dtype=float))
        for b in blends:
            log(f'  {b.name}: winds at {b.end_hand_m:.3f} m, GLI {b.end_gli:.2f}, '
                f'{b.events} events: ' + ('kept' if b.demo is not None else 'dropped'))
        kept = [b.demo for b in blends if b.demo is not None]
        log(f'  {len(kept)} of {len(blends)} interpolated demonstrations kept')
        demos = demos + kept
    return train_demos(demos, config, geom, kin, log, t0, levels,
                       profile.header(physics, source))


def train_demos(demos: list, config: TrainerConfig, geom, kin: BaxterKinematics, log=print,
                t0: float | None = None, levels: dict | None = None,
                profile: dict | None = None) -> model_file.TrainedModel:
    """:func:`train` on demonstrations already read (:class:`Demo`, each with its GLI);
    ``levels``: the winding levels (default: measured on ``demos``); ``profile``: the world
    profile for the header (:meth:`WorldProfile.header`; default: the default profile's)."""
    t0 = time.monotonic() if t0 is None else t0
    X = np.vstack([d.observations for d in demos])
    lengths = [len(d.t_s) for d in demos]
    gli = np.concatenate([d.gli for d in demos])
    hand = np.concatenate([d.hand_distance_m for d in demos])
    if config.states > len(X):
        raise ValueError(f'--states {config.states} is more than the {len(X)} samples')
    log(f'[2/4] initialising {config.states} states on {len(X)} samples (14-dim)')
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')           # k-means: empty clusters are dropped
        # the GLI forms the states (it is no emission): see init_from_sequences
        floor = np.repeat([config.min_std_position ** 2, config.min_std_velocity ** 2], 7)
        hmm = init_from_sequences(X, lengths, config.states, seed=config.seed,
                                  covariance_type=config.covariance, context=gli,
                                  variance_floor=floor)
    log(f'      {hmm.means_.shape[0]} states, {hmm.transmat_.nnz} transitions')
    log(f'[3/4] EM, at most {config.iterations} iterations')
    hmm.n_iter, hmm.tol = config.iterations, config.tol
    hmm.fit(X, lengths, progress=lambda i, ll, s: log(
        f'      iteration {i:3d}: log-likelihood {ll:14.1f}  {s:6.2f} s'))
    log('[4/4] pruning, per-state GLI and hand distance, winding levels')
    history, seconds = list(hmm.monitor_.history), list(hmm.monitor_.seconds)
    occupancy, _, _ = state_features(hmm, X, lengths, gli, hand)
    keep = (occupancy >= MIN_OCCUPANCY) & reachable(hmm)
    pruned = int((~keep).sum())
    if pruned:
        hmm = prune(hmm, keep)
    occupancy, state_gli, state_hand = state_features(hmm, X, lengths, gli, hand)
    levels = winding_levels(demos) if levels is None else levels
    limits = kin.arm_limits('right')
    header = {
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'parameters': {'states_requested': config.states, 'rate_hz': config.rate_hz,
                       'iterations': config.iterations, 'tol': config.tol, 'seed': config.seed,
                       'covariance_type': config.covariance,
                       'min_std_position_rad': config.min_std_position,
                       'min_std_velocity_rad_s': config.min_std_velocity,
                       'interpolate': config.interpolate},
        'versions': _versions(),
        'data': [{'bag': str(d.path), 'sha256': d.sha256, 'samples': len(d.t_s)}
                 for d in demos],
        'observations': ([f'{n} position (rad)' for n in RIGHT_ARM]
                         + [f'{n} velocity (rad/s)' for n in RIGHT_ARM]),
        'joint_names': list(RIGHT_ARM), 'rate_hz': config.rate_hz,
        'limits': {'lower': limits.lower.tolist(), 'upper': limits.upper.tolist(),
                   'velocity': limits.velocity.tolist()},
        'scene': geom.to_dict(), 'gli_levels': levels,
        'training': {'log_likelihood': history, 'iteration_seconds': seconds,
                     'seconds': time.monotonic() - t0, 'states_pruned': pruned},
        'hand_distance_range_m': [float(hand.min()), float(hand.max())],
        PROFILE_KEY: profile or world_profile(DEFAULT_PROFILE).header(source='not given'),
    }
    return model_file.TrainedModel(hmm, state_gli, state_hand, occupancy, header)




def profile_model(profile, model_path=None, log=print) -> model_file.TrainedModel:
    """The model at ``model_path``, or (None) one trained here on the world profile's own
    demonstrations (:class:`~klwind_ros.data.profiles.WorldProfile`) at its model size, the
    trainer's other defaults: what the benches and studies run when given no model."""
    if model_path:
        return model_file.load(model_path)
    t0 = time.monotonic()
    bags = profile.demo_bags()
    model = train(bags, TrainerConfig(states=profile.states), log=lambda line: None)
    log(f'trained on {len(bags)} {profile.name} demonstrations in '
        f'{time.monotonic() - t0:.0f} s: {model.n_states} states')
    return model
