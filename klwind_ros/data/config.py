"""ROS parameter files read without ROS (what a node's ``--params-file`` gives it)."""
from __future__ import annotations

from pathlib import Path

import yaml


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
