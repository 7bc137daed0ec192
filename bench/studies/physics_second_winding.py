"""Why the plunge winds the physics band once and not twice, and two searches for a second
winding (issue 16).

  .venv/bin/python bench/studies/physics_second_winding.py where
  .venv/bin/python bench/studies/physics_second_winding.py between [--iterations 6]
        [--population 12] [--seed 1] [--out out/second_between]
  .venv/bin/python bench/studies/physics_second_winding.py first [--iterations 6] [--population 10]
        [--std 0.12] [--seed 0] [--out out/second_first]

``where``: config/plunge.yaml's plunge (by way of its home pose, every step within 45% of the
URDF speeds, as the physics teacher runs it) from the band hooked, twice from hooked, and
from the band wound once (``band_start: wound1``); for each, the GLI before and after, the
largest GLI of the band with the arm's chain (above 0.5: round the arm, not the object), and
where the band lies along the object: the band nodes within 3 cm of the object's axis per
centimetre from its held end (the collar is at 6.4 to 7.6 cm, the head at the free end).

``between``: the cross-entropy method over a move between two plunges (the object tilted
about the horizontal, turned about the vertical, rolled about its own axis, raised or
lowered, over a duration) and the second plunge's own roll, roll_at, hand height, lean, push
and roll back, from the band as the nominal first plunge leaves it (that state is simulated
once and copied for every rollout). ``first``: the same over the first plunge's parameters
(bench/studies/physics_search.py's plunge ranges, around the nominal), each first plunge followed
by the nominal plunge again. Both score a rollout by ``klwind_ros.teach.search.score_of`` (its
end GLI less penalties for events; two windings measure about 2.8) and write every rollout
to ``rollouts.jsonl`` in ``--out``.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from klwind_ros.teach.search import (  # noqa: E402
    PLUNGE_PARAMS, Scene, cem, run_path, score_of, values_of, where_along)

#: the move between the passes and the second plunge: (name, low, high)
BETWEEN_PARAMS = (('tilt_deg', -30.0, 30.0), ('yaw_deg', -60.0, 60.0),
                  ('spin_deg', -270.0, 270.0), ('dz_m', -0.08, 0.08), ('move_s', 0.8, 2.5),
                  ('roll_deg', 150.0, 250.0), ('roll_at_deg', 97.0, 197.0),
                  ('hand_m', 0.25, 0.35), ('lean_deg', -20.0, 20.0), ('push_m', 0.0, 0.10),
                  ('roll2_deg', -150.0, 0.0))
PLUNGE_KEYS = ('roll_deg', 'roll_at_deg', 'hand_m', 'lean_deg', 'push_m', 'roll2_deg')


def where(args) -> int:
    from klwind_ros.core.band.world import make_world
    scene = Scene()
    print('| band start | plunges | GLI before | GLI after | largest GLI with the arm | events | '
          'band nodes near the axis per cm from the held end (cm: nodes), before | after |\n'
          '|---|---|---|---|---|---|---|---|')
    for start, n in (('hooked', 1), ('hooked', 2), ('wound1', 1)):
        times, path, _ = scene.path(scene.plunges([scene.plunge] * n))
        world = make_world('physics', scene.geom, scene.physics, start)
        gli, events, arm, states = run_path(scene, world, times, path)
        spots = [', '.join(f'{cm}: {k}' for cm, k in where_along(s).items()) for s in states]
        print(f'| {start} | {n} | {gli[0]:.2f} | {gli[-1]:.2f} | {arm:.2f} | '
              f'{", ".join(sorted(set(events))) or "none"} | {spots[0]} | {spots[1]} |',
              flush=True)
    return 0


def _between_rollout(scene, after_first, q_first, t_first, x):
    from klwind_ros.core.band.scene import object_mount
    from klwind_ros.teach.plunge import (RATE_HZ, min_jerk_steps, rotation_about,
                                         rotation_part)
    v = {n: lo + (c + 1) * 0.5 * (hi - lo) for (n, lo, hi), c in zip(BETWEEN_PARAMS, x)}
    p0, r0 = scene.home[:3, 3], scene.home[:3, :3]
    mount = object_mount(scene.geom)
    u0 = (r0 @ mount)[:, 2]
    tilt = rotation_about(np.cross(u0, [0.0, 0.0, 1.0]), math.radians(v['tilt_deg']))
    yaw = rotation_about([0.0, 0.0, 1.0], math.radians(v['yaw_deg']))
    poses = []
    for a in min_jerk_steps(max(int(v['move_s'] * RATE_HZ), 1)):
        r = rotation_part(yaw, a) @ rotation_part(tilt, a) @ r0
        r = rotation_about((r @ mount)[:, 2], math.radians(v['spin_deg']) * a) @ r
        poses.append((p0 + a * np.array([0.0, 0.0, v['dz_m']]), r))
    poses += [poses[-1]] * int(0.5 * RATE_HZ)
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = poses[-1][1], poses[-1][0]
    second = dataclasses.replace(scene.plunge, **{k: v[k] for k in PLUNGE_KEYS})
    poses += scene.plunges([second], out)
    times, path, ik_error = scene.path(poses, q_first)
    gli, events, arm, _ = run_path(scene, copy.deepcopy(after_first), times, path,
                                   t_first + 1.0 / RATE_HZ)
    return _result(gli, events, arm, ik_error, v)


def _result(gli, events, arm, ik_error, values, **extra) -> dict:
    """A rollout's log line: its score (:func:`score_of`) and what it is made of."""
    end = abs(float(gli[-1])) if len(gli) and 'diverged' not in events else 0.0
    score = score_of(end, events, arm > 0.5, ik_error)
    return {'score': round(score, 4), 'gli_end': round(end, 4), **extra,
            'gli_max': round(float(np.max(np.abs(gli))), 4), 'arm_gli': round(arm, 3),
            'events': sorted(set(events)),
            'values': {k: round(float(x), 5) for k, x in values.items()}}


def _first_rollout(scene, x):
    from klwind_ros.core.band.world import make_world

    first = dataclasses.replace(scene.plunge, **values_of('plunge', x))
    n_first = len(scene.plunges([first])) + 1
    times, path, ik_error = scene.path(scene.plunges([first, scene.plunge]))
    world = make_world('physics', scene.geom, scene.physics, 'hooked')
    gli, events, arm, _ = run_path(scene, world, times, path)
    return _result(gli, events, arm, ik_error, values_of('plunge', x),
                   gli_first=round(float(gli[min(n_first, len(gli) - 1)]), 4))


def between(args) -> int:
    from klwind_ros.core.band.world import make_world
    scene = Scene()
    times, path, _ = scene.path(scene.plunges([scene.plunge]))
    world = make_world('physics', scene.geom, scene.physics, 'hooked')
    gli, _, _, _ = run_path(scene, world, times, path, check_arm=False)
    print(f'after the nominal first plunge: GLI {gli[-1]:.3f}', flush=True)
    nominal = dict(zip(PLUNGE_KEYS, (getattr(scene.plunge, k) for k in PLUNGE_KEYS)))
    mean = np.array([0.0 if n not in nominal else 2 * (nominal[n] - lo) / (hi - lo) - 1
                     for n, lo, hi in BETWEEN_PARAMS])
    return cem(lambda x: _between_rollout(scene, world, path[-1], times[-1], x), mean, 0.5,
               args.out, args.seed, args.iterations, args.population)


def first(args) -> int:
    scene = Scene()
    mean = np.array([2 * (getattr(scene.plunge, n) - lo) / (hi - lo) - 1
                     for n, lo, hi in PLUNGE_PARAMS])
    return cem(lambda x: _first_rollout(scene, x), mean, args.std, args.out, args.seed,
               args.iterations, args.population)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    sub = p.add_subparsers(dest='command', required=True)
    sub.add_parser('where', help='where the band lies after one and two plunges')
    for name, population, seed, std in (('between', 12, 1, 0.5), ('first', 10, 0, 0.12)):
        s = sub.add_parser(name, help=f'search the {name} family')
        s.add_argument('--iterations', type=int, default=6)
        s.add_argument('--population', type=int, default=population)
        s.add_argument('--seed', type=int, default=seed)
        s.add_argument('--out', default=f'out/second_{name}')
        if name == 'first':
            s.add_argument('--std', type=float, default=std)
    args = p.parse_args(argv)
    return {'where': where, 'between': between, 'first': first}[args.command](args)


if __name__ == '__main__':
    raise SystemExit(main())
