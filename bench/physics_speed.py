"""Speed of the physics world: real-time factor at the chosen settings, on one core.

  .venv/bin/python bench/physics_speed.py [--repeats 3]

The path is the holding check's (hand distance 0.30 -> 0.20 -> 0.45 -> 0.30 m, 7 s at 100 Hz,
through the IK). Each row is one world (the scene's plain rod, and config/plunge.yaml's bladed
object and fork), band start and resolution; the reference, measured in the same
run on the same world, is MuJoCo's own stepping with no klwind_ros work around it
(mj_step for as many steps, from the state the path ended in): the ratio says what the
interface (forward kinematics, interpolation, contacts, events, GLI) costs. Each figure is
the fastest of --repeats runs, the two kinds interleaved. The last column is the same ratio
measured within each run (the run's wall time over the time spent inside its own mj_step
calls), which the machine's drifting speed cannot skew; its timer calls count as interface.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from klwind_ros.core.band.physics import PhysicsWorld, load_physics  # noqa: E402
from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.band.world import advance  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.teach.moves import hand_distance_path  # noqa: E402
from klwind_ros.files import load_poses  # noqa: E402
from klwind_ros.files import config_path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeats', type=int, default=3,
                        help='runs per row; the fastest of each is reported (default 3)')
    args = parser.parse_args(argv)
    kin = BaxterKinematics()
    poses = load_poses()
    left = np.array(poses['left_hold'])
    geom = load_scene(config_path('scene.yaml'))
    worlds = {'scene (rod)': load_physics(config_path('scene.yaml')),
              'plunge (bladed, fork)': load_physics(config_path('scene.yaml'),
                                                    config_path('plunge.yaml'))}
    times, path = hand_distance_path(kin, (0.30, 0.20, 0.45, 0.30), left,
                                     np.array(poses['start_right']))
    simulated = times[-1]
    print(f'physics world speed, {os.cpu_count()} cores (one used), mujoco '
          f'{mujoco.__version__}, {simulated:.1f} s simulated')
    print('| world | start | nodes, time step | world.update (real-time factor) | mj_step '
          'alone (real-time factor) | interface overhead | the same, within the run |')
    print('|---|---|---|---|---|---|---|')
    from dataclasses import replace
    rows = [(name, start, replace(chosen, nodes=n, timestep_s=dt))
            for name, chosen in worlds.items()
            for start, n, dt in (('hooked', 48, 0.001), ('wound2', 48, 0.001),
                                 ('wound2', 80, 0.0005), ('wound2', 96, 0.0005))]
    bare_step = mujoco.mj_step
    for name, start, settings in rows:
        # best of --repeats, the path and the bare stepping interleaved: this machine's speed
        # wanders by tens of percent within a minute
        walls, bares, ratios = [], [], []
        for _ in range(args.repeats):
            world = PhysicsWorld(geom, settings, start)
            inside = [0.0]

            def timed_step(m, d):
                t = time.perf_counter()
                bare_step(m, d)
                inside[0] += time.perf_counter() - t
            mujoco.mj_step = timed_step
            try:
                t0 = time.perf_counter()
                for t, q in zip(times, path):
                    advance(world, kin, q, left, t)
                walls.append(time.perf_counter() - t0)
            finally:
                mujoco.mj_step = bare_step
            ratios.append(walls[-1] / inside[0])
            steps = int(round(simulated / settings.timestep_s))
            m, d = world.model, world.data
            t0 = time.perf_counter()
            for _ in range(steps):
                bare_step(m, d)
            bares.append(time.perf_counter() - t0)
        wall, bare = min(walls), min(bares)
        print(f'| {name} | {start} | {settings.nodes}, {settings.timestep_s * 1e3:g} ms | '
              f'{simulated / wall:.1f} | {simulated / bare:.1f} | {wall / bare:.2f}x | '
              f'{min(ratios):.2f}x |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
