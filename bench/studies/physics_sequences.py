"""Plunges and valves in a row on variants of the physics object, at any band resolution
(issue 29's searches, session 16: docs/physics_world.md, "Convergence").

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
smoothed over 110 ms: the IK's clamp, or the same motion held away from it) and ``name``.
Prints one JSON line per case: the GLI after each step and where the band lies along the
object (band nodes within 3 cm of its axis, per cm from the held end), the IK's worst position
error (mm) per step, the events, the wrist roll's highest value, the hand distance's range over
the run (m), wall and simulated seconds.
A study tool, not a product path: its cases are the searches' scratch.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

_SETUP: dict = {}


def setup() -> dict:
    """Kinematics, config/plunge.yaml's physics and manoeuvre, the left arm, the home."""
    if not _SETUP:
        from klwind_ros.core.band.scene import load_scene
        from klwind_ros.core.robot.kinematics import BaxterKinematics
        from klwind_ros.teach import plunge_teacher as pt
        from klwind_ros.teach.plunge import load_winding
        from klwind_ros.files import config_path, load_poses
        kin = BaxterKinematics()
        physics, winding = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
        left = np.asarray(load_poses()['left_hold'], dtype=float)
        home = pt.home_pose(kin, left, np.asarray(load_poses()['start_right'], dtype=float))
        _SETUP.update(kin=kin, physics=physics, winding=winding, left=left, home=home,
                      geom=load_scene(config_path('scene.yaml')))
    return _SETUP


def where(state) -> str:
    """Band nodes within 3 cm of the object's axis, per whole cm from its held end."""
    u = state.rod[-1] - state.rod[0]
    u = u / np.linalg.norm(u)
    d = state.band - state.rod[0]
    a = d @ u
    near = np.linalg.norm(d - a[:, None] * u, axis=1) < 0.03
    cm, count = np.unique(np.floor(a[near] * 100).astype(int), return_counts=True)
    return ' '.join(f'{k}:{v}' for k, v in zip(cm.tolist(), count.tolist()))


def _world(case: dict, physics):
    from klwind_ros.core.band.physics import PhysicsWorld
    twist = case.get('part_twist_deg')
    if twist is None:
        return PhysicsWorld(setup()['geom'], physics, case.get('start', 'hooked'))

    class Turned(PhysicsWorld):
        """The object's boxes turned about its axis (the object held turned)."""

        def _xml(self, points, spread_local):
            xml = super()._xml(points, spread_local)
            for part in ('object_collar', 'object_blade', 'object_head'):
                xml = xml.replace(f'<geom name="{part}" type="box"',
                                  f'<geom name="{part}" euler="0 0 {twist}" type="box"')
            return xml
    return Turned(setup()['geom'], physics, case.get('start', 'hooked'))


def run(case: dict) -> dict:
    """One case (see the module docstring)."""
    from klwind_ros.core.band.physics import PhysicsDiverged, tool_peg
    from klwind_ros.core.band.world import advance
    from klwind_ros.teach import plunge as pl
    from klwind_ros.teach.moves import holding_pose, ik_path
    s = setup()
    kin, left, geom = s['kin'], s['left'], s['geom']
    home = s['home'] if not case.get('home_m') else holding_pose(kin, case['home_m'], left,
                                                                 s['home'])
    nodes, step_ms = case['res'].split('@')
    physics = dataclasses.replace(s['physics'], nodes=int(nodes),
                                  timestep_s=float(step_ms) * 1e-3, **case.get('physics', {}))
    world = _world(case, physics)
    grip, left_pose = kin.gripper_poses(home, left)
    peg, axis = tool_peg(left_pose, physics.peg_offset_m, physics.peg_axis)
    state = advance(world, kin, home, left, 0.0)
    out = [('start', round(state.gli, 3), where(state))]
    q, t0, events, end, w2, hands = home, 0.0, set(), grip, -np.inf, [state.hand_distance_m]
    wall = time.perf_counter()
    try:
        for kind, over in case['steps']:
            if kind == 'home':          # the next plunges settle at, and return to, this home
                home = holding_pose(kin, over['hand_m'], left, q)
                grip = kin.gripper_poses(home, left)[0]
                continue
            if kind == 'plunge':
                poses = pl.plunge_poses(dataclasses.replace(s['winding'].first, **over), end,
                                        peg, axis, geom, grip)
            else:
                poses = pl.valve_poses(dataclasses.replace(s['winding'].valve, **over), end,
                                       geom)
            times, path, _ = ik_path(kin, q, poses, rate_hz=100.0, speed_margin=0.45)
            worst, _ = pl.ik_errors(kin, path, poses, left)
            if case.get('w2cap') is not None:
                capped = np.minimum(path[:, 6], case['w2cap'])
                padded = np.concatenate([np.full(5, capped[0]), capped, np.full(5, capped[-1])])
                path = path.copy()
                path[:, 6] = np.convolve(padded, np.ones(11) / 11, 'valid')
            for t, qq in zip(times, path):
                state = advance(world, kin, qq, left, t0 + 1e-3 + t)
                events |= set(state.events)
                hands.append(state.hand_distance_m)
            w2 = max(w2, float(path[:, 6].max()))
            q, t0 = path[-1], t0 + 1e-3 + times[-1]
            end = np.eye(4)
            end[:3, 3], end[:3, :3] = poses[-1]
            out.append((kind, round(state.gli, 3), where(state), round(worst[0] * 1e3, 2)))
    except PhysicsDiverged as exc:
        out.append(('diverged', str(exc)))
    return {'name': case.get('name', ''), 'res': case['res'], 'steps': out,
            'events': sorted(events), 'w2max': round(w2, 3),
            'hand_m': [round(min(hands), 4), round(max(hands), 4)],
            'wall_s': round(time.perf_counter() - wall, 1), 'simulated_s': round(t0, 1)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('cases', type=Path)
    p.add_argument('--workers', type=int, default=2)
    args = p.parse_args(argv)
    cases = json.loads(args.cases.read_text())
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool:
        for row in pool.map(run, cases):
            print(json.dumps(row), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
