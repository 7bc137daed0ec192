"""The embedded default model: trained once from the shipped demonstrations, then cached.

With no model given, the planner and ``simulate`` use the model the trainer makes from the
ten demonstrations that ship with the package (``bags/`` of a checkout, ``share/klwind_ros/
bags/`` of an install) with its default settings. It is built on first use (about a minute on
two cores) and cached under ``$KLWIND_CACHE_DIR`` (default ``$XDG_CACHE_HOME/klwind_ros``,
else ``~/.cache/klwind_ros``), in a file named by a key over the bags' SHA-256, the trainer's
settings and the klwind_ros version: new demonstrations or settings make a new model, and an
old one is never used for them. Two processes that need it at once build it once (a lock).
"""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
from pathlib import Path

from .. import __version__
from . import model_file
from .training import TrainerConfig, train
from .training_data import bag_sha256


def shipped_bags() -> list[Path]:
    """The shipped demonstrations: the install's share folder, or the checkout's bags/."""
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory('klwind_ros')) / 'bags')
    except (ImportError, LookupError, ValueError, OSError):
        pass
    candidates.append(Path(__file__).resolve().parents[2] / 'bags')
    for folder in candidates:
        bags = sorted(p for p in folder.glob('demo_*') if (p / 'metadata.yaml').exists())
        if bags:
            return bags
    raise FileNotFoundError('no shipped demonstrations found (looked in '
                            + ', '.join(str(c) for c in candidates) + ')')


def cache_dir() -> Path:
    if os.environ.get('KLWIND_CACHE_DIR'):
        return Path(os.environ['KLWIND_CACHE_DIR'])
    base = os.environ.get('XDG_CACHE_HOME') or str(Path.home() / '.cache')
    return Path(base) / 'klwind_ros'


def cache_key(bags: list[Path], config: TrainerConfig) -> str:
    """A key over what the model depends on: the bags' bytes, the settings, the version."""
    content = {'bags': [bag_sha256(b) for b in bags], 'config': config.to_dict(),
               'klwind_ros': __version__, 'model_format': model_file.VERSION}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]


def default_model(log=print, config: TrainerConfig = TrainerConfig()
                  ) -> tuple[model_file.TrainedModel, Path]:
    """The default model and its file: loaded from the cache, or trained and cached first.

    A cached file that does not load (truncated by a full disk or a killed copy, or edited)
    is built again, with a log line saying why, instead of failing every later start."""
    bags = shipped_bags()
    folder = cache_dir()
    path = folder / f'default_model_{cache_key(bags, config)}.npz'
    if path.exists():
        try:
            return model_file.load(path), path
        except ValueError as exc:
            log(f'the cached default model does not load ({exc}): building it again')
    folder.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix('.lock'), 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)              # another process may be building it
        try:
            return model_file.load(path), path        # built meanwhile by that process
        except ValueError:
            pass
        log(f'building the default model from the {len(bags)} shipped demonstrations '
            f'with the trainer\'s defaults, once (about a minute) -> {path}')
        model_file.save(train(bags, config, log=lambda line: None), path, force=True)
    return model_file.load(path), path
