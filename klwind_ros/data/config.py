"""The package's configuration files, found the same way from an install and a checkout."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

POSE_NAMES = ('start_right', 'left_hold')


def config_path(name: str) -> Path:
    """A file of the package's config folder: the installed share directory, or the source
    tree's config/ when running from a checkout."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory('klwind_ros')) / 'config' / name
        if path.exists():
            return path
    except (ImportError, LookupError, ValueError, OSError):   # not installed: a checkout
        pass
    return Path(__file__).resolve().parents[2] / 'config' / name


@lru_cache(maxsize=4)
def _read_poses(path: str) -> dict:
    data = yaml.safe_load(Path(path).read_text()) or {}
    poses = data.get('poses', {})
    out = {}
    for name in POSE_NAMES:
        q = np.asarray(poses.get(name, ()), dtype=float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError(f'{path}: pose {name} must be 7 finite angles (rad)')
        out[name] = tuple(float(v) for v in q)
    return out


def load_poses(path: str | Path | None = None) -> dict[str, tuple[float, ...]]:
    """Named arm poses (rad, s0..w2) from ``config/poses.yaml``: ``start_right`` (the
    demonstrations' start) and ``left_hold`` (the left arm holding the tool)."""
    return dict(_read_poses(str(path or config_path('poses.yaml'))))


def load_node_params(path: str | Path, node: str = 'planner') -> dict:
    """The ``ros__parameters`` of ``node`` in a ROS parameter file, as a dict (what a
    ``--params-file`` gives the node); ValueError naming the file."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
        params = data[node]['ros__parameters']
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ValueError(f'{path}: no {node}: ros__parameters: '
                         f'{" ".join(str(exc).split())}') from None
    if not isinstance(params, dict):
        raise ValueError(f'{path}: {node}: ros__parameters is not a mapping')
    return dict(params)
