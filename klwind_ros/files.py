"""The package's files: its config folder, found the same way from an install and a checkout,
and the named arm poses in it. On the ground floor (no layer below it): the core, the data
layer, the nodes and the tools all find their files here."""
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
    return Path(__file__).resolve().parents[1] / 'config' / name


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
