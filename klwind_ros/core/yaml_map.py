"""YAML files of settings read as mappings: one rule for the scene, physics and plunge files.

A settings file is a mapping of sections, each a mapping of settings. A file that is a list
(or ``[]``), or a section that is one, is refused with a line naming the file and the
section, instead of being read as "no settings" (defaults, silently) or failing later with a
traceback.
"""
from __future__ import annotations

from pathlib import Path

import yaml


def read_mapping(path: str | Path, what: str) -> dict:
    """The YAML file at ``path`` as a dict ({} for an empty file); ValueError naming the file
    (and ``what`` it should hold) if it cannot be read or is not a mapping."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f'{path}: cannot read {what}: {" ".join(str(exc).split())}') from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f'{path}: {what}: the file is a YAML {type(data).__name__}, not a '
                         'mapping of settings')
    return data


def section(data: dict, key: str, path: str | Path) -> dict:
    """``data[key]`` as a dict ({} when absent or empty); ValueError naming the file and the
    section if it is something else (a list, ``[]``, a number)."""
    value = data.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ValueError(f'{path}: {key}: is a YAML {type(value).__name__}, not a mapping of '
                         'settings')
    return dict(value)
