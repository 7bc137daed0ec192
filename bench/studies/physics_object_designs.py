"""Object designs for a second plunge winding (issue 16): where each plunge leaves its wrap.

  .venv/bin/python bench/studies/physics_object_designs.py table [--only NAME ...]
  .venv/bin/python bench/studies/physics_object_designs.py search [--iterations 8]
        [--population 12] [--seed 0] [--out out/designs_search]

The plunge (config/plunge.yaml) winds the collared object once; a second plunge adds
nothing, because the first leaves its new wrap on the head's side of the collar
(docs/physics_world.md). ``table`` runs two plunges (by way of the home pose, as the physics
teacher runs them) on objects changed one way each: a second collar, a second head in the
middle of the rod or beyond the first, the collar moved toward the head, a ramp (a square
frustum: the collar's face on the hand's side, narrowing to the rod toward the head), a longer
rod, more friction, torsional and rolling friction (``condim`` 6: a band with a contact patch),
and a head-up tilt between the plunges. For each: the GLI after each plunge and where the band
lies along the object (band nodes within 3 cm of its axis per cm from the held end, as
bench/studies/physics_second_winding.py's ``where``). Two windings measure about 2.8.

``search``: the cross-entropy method over a second head in the middle of the rod (size and
place), a move between the plunges (tilt about the horizontal, up or down, over a duration)
and the second plunge's own roll, roll_at, hand height, lean, push and roll back; each
rollout from the hooked band, scored by ``klwind_ros.teach.search.score_of`` with the first
plunge required to wind (GLI 1.7; otherwise its GLI less 1).

The parts are added here, in a subclass of the physics world's model (``DesignWorld``), not
in the product's settings: none of them winds twice.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from klwind_ros.core.band.physics import PhysicsWorld  # noqa: E402
from klwind_ros.teach.search import Scene, cem, run_path, score_of, where_along  # noqa: E402

WOUND_ONCE = 1.7


@dataclasses.dataclass
class Design:
    """An object (and a move between the plunges) changed from config/plunge.yaml's."""

    name: str
    physics: dict = dataclasses.field(default_factory=dict)   # PhysicsSettings overrides
    rod_length_m: float | None = None
    boxes: tuple = ()          # (name, (3,) size, centre from the rod base), like the collar
    ramps: tuple = ()          # (name, z0, r0, z1, r1): square frustum, half sizes r
    condim: int = 3
    between: dict | None = None     # tilt_deg, dz_m, move_s: a move between the plunges
    plunge: dict = dataclasses.field(default_factory=dict)    # Plunge overrides, both


class DesignWorld(PhysicsWorld):
    """The physics world with a design's extra object parts and contact dimension."""

    def __init__(self, geom, settings, start, design: Design) -> None:
        self.design = design
        super().__init__(geom, settings, start)

    def _xml(self, points, spread_local) -> str:
        xml = super()._xml(points, spread_local)
        d = self.design
        if d.condim != 3:
            xml = xml.replace('condim="3"', f'condim="{d.condim}"')
        found = re.search(r'<geom name="object_(collar|head)"[^>]*/>', xml)
        model = found.group(0)
        parts, meshes = '', ''
        for name, size, centre in d.boxes:
            part = re.sub(r'pos="0 0 [^"]*"', f'pos="0 0 {self.geom.rod_offset_m + centre}"',
                          model)
            part = re.sub(r' size="[^"]*"', ' size="%g %g %g"' % tuple(0.5 * np.asarray(size)),
                          part)
            parts += re.sub(r'name="[^"]*"', f'name="object_{name}"', part)
        for name, z0, r0, z1, r1 in d.ramps:
            corners = [(r * math.sqrt(2) * math.cos(a), r * math.sqrt(2) * math.sin(a), z)
                       for z, r in ((z0, r0), (z1, r1))
                       for a in np.pi / 4 + np.pi / 2 * np.arange(4)]
            meshes += (f'<mesh name="{name}" vertex="'
                       + ' '.join(f'{v:.6f}' for v in np.ravel(corners)) + '"/>')
            part = model.replace('type="box"', 'type="mesh"')
            part = re.sub(r' size="[^"]*"', f' mesh="{name}"', part)
            part = re.sub(r' pos="[^"]*"', f' pos="0 0 {self.geom.rod_offset_m}"', part)
            parts += re.sub(r'name="[^"]*"', f'name="object_{name}"', part)
        xml = xml.replace(model, model + parts)
        if meshes:
            xml = xml.replace('<worldbody>', f'<asset>{meshes}</asset>\n  <worldbody>', 1)
        return xml


def between_poses(scene, tilt_deg=0.0, dz_m=0.0, move_s=1.5, hold_s=0.5):
    """Gripper poses from home: tilted about the horizontal at right angles to the object
    (positive: the head up) and raised ``dz_m`` over ``move_s``, held, and back."""
    from klwind_ros.core.band.scene import object_mount
    from klwind_ros.teach.plunge import (RATE_HZ, min_jerk_steps, rotation_about,
                                         rotation_part)
    p0, r0 = scene.home[:3, 3], scene.home[:3, :3]
    u0 = (r0 @ object_mount(scene.geom))[:, 2]
    tilt = rotation_about(np.cross(u0, [0.0, 0.0, 1.0]), math.radians(tilt_deg))
    poses = [(p0 + a * np.array([0.0, 0.0, dz_m]), rotation_part(tilt, a) @ r0)
             for a in min_jerk_steps(max(int(move_s * RATE_HZ), 1))]
    poses += [poses[-1]] * int(hold_s * RATE_HZ)
    return poses + poses[::-1][:int(move_s * RATE_HZ)]


def run(design: Design, scene=None, second: dict | None = None) -> list[dict]:
    """Two plunges (and the design's move between them) from the hooked band: per part, the
    GLI at its end, its events, the IK error (m, rad) and where the band lies."""
    scene = scene or Scene()
    geom = scene.geom if design.rod_length_m is None else \
        dataclasses.replace(scene.geom, rod_length_m=design.rod_length_m)
    physics = dataclasses.replace(scene.physics, **design.physics)
    first = dataclasses.replace(scene.plunge, **design.plunge)
    plunges = [('plunge 1', first)]
    if design.between is not None:
        plunges.append(('between', design.between))
    plunges.append(('plunge 2', dataclasses.replace(first, **(second or {}))))
    world = DesignWorld(geom, physics, 'hooked', design)
    saved, scene.geom = scene.geom, geom
    out, q, t0 = [], None, 0.0
    try:
        for label, what in plunges:
            poses = between_poses(scene, **what) if label == 'between' else \
                scene.plunges([what])
            times, path, ik_error = scene.path(poses, q)
            gli, events, _, states = run_path(scene, world, times, path, t0, check_arm=False)
            out.append({'part': label, 'gli': float(gli[-1]), 'events': sorted(set(events)),
                        'ik_error': [float(v) for v in ik_error],
                        'where': where_along(states[1])})
            q, t0 = path[-1], t0 + times[-1] + 1e-3
            if 'diverged' in events:
                break
    finally:
        scene.geom = saved
    return out


def designs() -> list[Design]:
    head = (0.04, 0.06, 0.02)
    small = (0.03, 0.045, 0.02)
    collar = (0.08, 0.08, 0.012)
    return [
        Design('nominal (config/plunge.yaml)'),
        Design('second collar at 10 cm, first at 6', {'collar_position_m': 0.06},
               boxes=(('collar2', collar, 0.10),)),
        Design('second collar at 12 cm', boxes=(('collar2', collar, 0.12),)),
        Design('collar at 10 cm', {'collar_position_m': 0.10}),
        Design('collar at 12 cm', {'collar_position_m': 0.12}),
        Design('collar at 14.5 cm (by the head)', {'collar_position_m': 0.145}),
        Design('collar against the head (15.4 cm)', {'collar_position_m': 0.154}),
        Design('a second head (4 x 6 cm) at 12 cm', boxes=(('head1', head, 0.12),)),
        Design('a second head (4 x 6 cm) at 13 cm', boxes=(('head1', head, 0.13),)),
        Design('a small second head (3 x 4.5 cm) at 12 cm', boxes=(('head1', small, 0.12),)),
        Design('a small second head (3 x 4.5 cm) at 13 cm', boxes=(('head1', small, 0.13),)),
        Design('ramp 8 -> 3.2 cm over 3 cm instead of the collar', {'object_shape': 'headed'},
               ramps=(('ramp', 0.064, 0.04, 0.094, 0.016),)),
        Design('ramp over 6 cm', {'object_shape': 'headed'},
               ramps=(('ramp', 0.064, 0.04, 0.124, 0.016),)),
        Design('ramp over 8 cm', {'object_shape': 'headed'},
               ramps=(('ramp', 0.064, 0.04, 0.144, 0.016),)),
        Design('ramp over 6 cm, head up 30 deg between', {'object_shape': 'headed'},
               ramps=(('ramp', 0.064, 0.04, 0.124, 0.016),), between={'tilt_deg': 30.0}),
        Design('head up 30 deg between', between={'tilt_deg': 30.0}),
        Design('small second head at 13 cm, head up 30 deg between',
               boxes=(('head1', small, 0.13),), between={'tilt_deg': 30.0}),
        Design('rod 21 cm, hand 0.35 m', rod_length_m=0.21, plunge={'hand_m': 0.35}),
        Design('rod 21 cm, a second head at 16-19 cm, hand 0.35 m', rod_length_m=0.21,
               boxes=(('head1', (0.04, 0.06, 0.03), 0.175),), plunge={'hand_m': 0.35}),
        Design('rod 21 cm, second collar at 13 cm, hand 0.35 m', rod_length_m=0.21,
               boxes=(('collar2', collar, 0.13),), plunge={'hand_m': 0.35}),
        Design('friction 1.2', {'friction': 1.2}),
        Design('friction 2.0', {'friction': 2.0}),
        Design('condim 6 (torsional and rolling friction)', condim=6),
        Design('condim 6, friction 1.6', {'friction': 1.6}, condim=6),
    ]


def _where(w: dict) -> str:
    return ', '.join(f'{cm}: {n}' for cm, n in w.items()) or '-'


def table(args) -> int:
    scene = Scene()
    print('| design | GLI after plunge 1 | band along the object (cm: nodes) | between: GLI, '
          'IK error (m, rad), band | GLI after plunge 2 | band | events |\n'
          '|---|---|---|---|---|---|---|')
    for d in designs():
        if args.only and not any(o in d.name for o in args.only):
            continue
        t0 = time.monotonic()
        parts = {p['part']: p for p in run(d, scene)}
        one, two = parts['plunge 1'], parts.get('plunge 2')
        mid = parts.get('between')
        mid_txt = '-' if mid is None else (f'{mid["gli"]:.2f}, {mid["ik_error"][0]:.3f} / '
                                           f'{mid["ik_error"][1]:.2f}, {_where(mid["where"])}')
        events = sorted({e for p in parts.values() for e in p['events']})
        print(f'| {d.name} | {one["gli"]:.2f} | {_where(one["where"])} | {mid_txt} | '
              f'{two["gli"] if two else float("nan"):.2f} | '
              f'{_where(two["where"]) if two else "-"} | {", ".join(events) or "none"} |',
              flush=True)
        print(f'  ({time.monotonic() - t0:.0f} s)', file=sys.stderr, flush=True)
    return 0


#: the search's parameters: (name, low, high)
SEARCH_PARAMS = (('head_w_m', 0.025, 0.05), ('head_z_m', 0.10, 0.14),
                 ('tilt_deg', -35.0, 35.0), ('dz_m', -0.05, 0.05), ('move_s', 0.8, 2.5),
                 ('roll_deg', 150.0, 250.0), ('roll_at_deg', 97.0, 197.0),
                 ('hand_m', 0.25, 0.35), ('lean_deg', -20.0, 20.0), ('push_m', 0.0, 0.10),
                 ('roll2_deg', -150.0, 0.0))


def _search_rollout(scene, x) -> dict:
    v = {n: lo + (c + 1) * 0.5 * (hi - lo) for (n, lo, hi), c in zip(SEARCH_PARAMS, x)}
    design = Design('search', boxes=(('head1', (v['head_w_m'], 1.5 * v['head_w_m'], 0.02),
                                      v['head_z_m']),),
                    between={k: v[k] for k in ('tilt_deg', 'dz_m', 'move_s')})
    second = {k: v[k] for k in ('roll_deg', 'roll_at_deg', 'hand_m', 'lean_deg', 'push_m',
                                'roll2_deg')}
    parts = {p['part']: p for p in run(design, scene, second)}
    one, two = parts['plunge 1'], parts.get('plunge 2')
    events = sorted({e for p in parts.values() for e in p['events']})
    ik = np.max([p['ik_error'] for p in parts.values()], axis=0)
    if one['gli'] < WOUND_ONCE or two is None:
        score = one['gli'] - 1.0
    else:
        score = score_of(abs(two['gli']), events, False, ik)     # adds 'ik_miss' to events
    return {'score': round(score, 4), 'gli_first': round(one['gli'], 4),
            'gli_end': round(two['gli'], 4) if two else None, 'events': events,
            'ik_error': np.round(ik, 4).tolist(),
            'where': {k: _where(p['where']) for k, p in parts.items()},
            'values': {k: round(float(x), 6) for k, x in v.items()}}


def search(args) -> int:
    scene = Scene()
    # from a second head of 3.75 x 5.6 cm at 12 cm, no move between, the nominal plunge again
    nominal = {'head_w_m': 0.0375, 'head_z_m': 0.12, 'tilt_deg': 0.0, 'dz_m': 0.0,
               'move_s': 1.5, **{k: getattr(scene.plunge, k) for k in (
                   'roll_deg', 'roll_at_deg', 'hand_m', 'lean_deg', 'push_m', 'roll2_deg')}}
    mean = np.array([2 * (nominal[n] - lo) / (hi - lo) - 1 for n, lo, hi in SEARCH_PARAMS])
    return cem(lambda x: _search_rollout(scene, x), mean, 0.5, args.out, args.seed,
               args.iterations, args.population)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = p.add_subparsers(dest='command', required=True)
    t = sub.add_parser('table', help='two plunges on each design')
    t.add_argument('--only', nargs='+', default=[], help='designs whose name contains these')
    s = sub.add_parser('search', help='CEM over a mid-rod head, a move and the second plunge')
    s.add_argument('--iterations', type=int, default=8)
    s.add_argument('--population', type=int, default=12)
    s.add_argument('--seed', type=int, default=0)
    s.add_argument('--out', default='out/designs_search')
    args = p.parse_args(argv)
    return {'table': table, 'search': search}[args.command](args)


if __name__ == '__main__':
    raise SystemExit(main())
