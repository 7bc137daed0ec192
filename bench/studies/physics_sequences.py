"""Plunges and valves in a row on variants of the physics object, at any band resolution
(issue 29's searches of 2026-12-24: docs/physics_world.md, "Convergence").

  .venv/bin/python bench/studies/physics_sequences.py CASES.json [--workers 2]

CASES.json is a list of cases, each a mapping: ``res`` ('80@0.5': nodes @ time step in ms),
``steps`` (a list of ['plunge', {Plunge overrides}], ['valve', {Valve overrides}] or
['home', {'hand_m': H}] (the plunges after it settle at and return to the holding pose at H),
run from the plunge's home in turn, each from where the last left the object; the plunge's
overrides are of config/plunge.yaml's first plunge), and optionally ``physics`` (PhysicsSettings
overrides, e.g. a plate collar: {"object_shape": "collared", "collar_size_m": [0.08, 0.015,
0.012]}), ``start`` (hooked, wound1, wound2), ``home_m`` (the home's hand distance, m; default
the plunge's 0.30), ``part_twist_deg`` (the object's boxes turned about its axis: the object
held turned in the grip), ``w2cap`` (the wrist roll capped at this angle, rad, the cap's corner
smoothed over 110 ms: the IK's clamp, or the same motion held away from it), ``accel_limit``
(rad/s^2: each step's path, capped, retimed by klwind_ros.teach.moves.retime so that no joint's
velocity changes faster than this over 50 ms) and ``name``.
Prints one JSON line per case: the GLI after each step and where the band lies along the
object (band nodes within 3 cm of its axis, per cm from the held end), the IK's worst position
error (mm) per step, the events, the wrist roll's highest value, the hand distance's range over
the run and per step (m), the band tension's range per step (N), the path's largest joint
acceleration over 50 ms (rad/s^2) and its closest approach to a URDF joint limit (rad), wall and
simulated seconds.
A study tool, not a product path: its cases are the searches' scratch.
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from klwind_ros.teach.search import run_sequence  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('cases', type=Path)
    p.add_argument('--workers', type=int, default=2)
    args = p.parse_args(argv)
    cases = json.loads(args.cases.read_text())
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool:
        for row in pool.map(run_sequence, cases):
            print(json.dumps(row), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
