"""Where a run's figures come from: the commit of the tree that made them, when, on what.

Written into a run's ``run.json`` (the main job, a sweep) so that a table in ``docs/`` names
the code it measured; the history of older figures lives in git, not in the docs."""
from __future__ import annotations

import datetime
import os
import platform
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(['git', '-C', str(REPO), *args], capture_output=True, text=True,
                             timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance() -> dict:
    """The commit (short hash; None outside a git clone), whether tracked files other than
    the Markdown pages and the figures under docs/ differ from it (``changed``: those are what
    runs publish into and people write beside, not what they measure), the date (UTC, ISO)
    and the machine's cores."""
    commit = _git('rev-parse', '--short=7', 'HEAD')
    changed = None
    if commit is not None:
        changed = bool(_git('status', '--porcelain', '--untracked-files=no', '--', '.',
                            ':(exclude)docs', ':(exclude)*.md'))
    return {'commit': commit, 'changed': changed,
            'date': datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d'),
            'cores': os.cpu_count(), 'python': platform.python_version()}


def describe(meta: dict) -> str:
    """'commit abc1234, 2026-12-25, 2 cores' (with 'and changes' where the tree differed)."""
    commit = meta.get('commit')
    where = (f'commit {commit}' + (' and changes' if meta.get('changed') else '')
             if commit else 'outside a git clone')
    return f'{where}, {meta.get("date", "?")}, {meta.get("cores", "?")} cores'
