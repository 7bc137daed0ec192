"""Many independent physics rollouts at once: one by one, threads, processes, MuJoCo's rollout.

  .venv/bin/python bench/physics_batch.py [--rollouts 8] [--workers N]

Each rollout is the holding path of bench/physics_speed.py (7 s simulated at 100 Hz through
the IK, the plunge's bladed object and fork, the band wound twice), in a world of its own, at
the default resolution (48 nodes, 1 ms) and at a converged one (80 nodes, 0.5 ms). The
searches and sweeps run such rollouts by the hundred (the manoeuvre searches, the convergence
study, the teacher's seeds). Ways to run N of them, each timed in this run:

- one by one: today's loop, in one process;
- threads: the worlds in a thread pool of ``--workers`` (MuJoCo's bindings release the GIL
  inside mj_step, so the physics of two worlds can overlap; the per-update Python cannot);
- processes: a process pool of ``--workers``, as the searches use;
- and, for one world, MuJoCo's ``rollout`` (no Python call per step) for the 5 steps between
  two contact scans, against the world's own loop over them, from the same state.

Every way must give every rollout's band to the bit (checked); the table gives rollouts per
second and the ratio to one by one, each the faster of two runs, the ways interleaved. Figures: docs/performance.md.
"""
from __future__ import annotations

import argparse
import copy
import functools
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.band.physics import PhysicsWorld, load_physics  # noqa: E402
from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.band.world import advance  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.files import config_path, load_poses  # noqa: E402
from klwind_ros.teach.moves import hand_distance_path  # noqa: E402

RESOLUTIONS = ((48, 0.001), (80, 0.0005))


@functools.lru_cache(maxsize=1)
def _path():
    """The holding path's times and right-arm joints, and the left arm (computed once per
    process: the IK is not the physics being timed)."""
    kin = BaxterKinematics()
    poses = load_poses()
    left = np.array(poses['left_hold'])
    times, path = hand_distance_path(kin, (0.30, 0.20, 0.45, 0.30), left,
                                     np.array(poses['start_right']))
    return times, path, left


def _world(nodes: int, timestep_s: float, updates: int | None = None) -> PhysicsWorld:
    """A world (and a kinematics) of its own, wound twice, taken along the first ``updates``
    of the path (all of it by default)."""
    geom = load_scene(config_path('scene.yaml'))
    settings = replace(load_physics(config_path('scene.yaml'), config_path('plunge.yaml')),
                       nodes=nodes, timestep_s=timestep_s)
    times, path, left = _path()
    kin = BaxterKinematics()
    world = PhysicsWorld(geom, settings, 'wound2')
    for t, q in zip(times[:updates], path[:updates]):
        advance(world, kin, q, left, t)
    return world


def rollout(nodes: int, timestep_s: float) -> np.ndarray:
    """One rollout in a world of its own; its band at the end."""
    return _world(nodes, timestep_s).band()


def _path_len(_) -> int:
    return len(_path()[0])


def _timed(run) -> tuple[float, list]:
    t0 = time.perf_counter()
    bands = run()
    return time.perf_counter() - t0, bands


def chunk_rollout(nodes: int, timestep_s: float, repeats: int = 300) -> tuple[float, float]:
    """Microseconds for the 5 steps between two contact scans: the world's own loop (mocap
    copies and mj_step per step) against one ``mujoco.rollout`` call, from the same state, to
    the same bits."""
    import mujoco
    import mujoco.rollout
    world = _world(nodes, timestep_s, 100)
    m, d = world.model, world.data
    other = copy.copy(d)
    pos, quat = d.mocap_pos.copy(), d.mocap_quat.copy()
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    control_spec = int(mujoco.mjtState.mjSTATE_MOCAP_POS | mujoco.mjtState.mjSTATE_MOCAP_QUAT)
    control = np.tile(np.concatenate([pos.ravel(), quat.ravel()]), (1, 5, 1))
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, other, state, spec)
    runner = mujoco.rollout.Rollout(nthread=0)

    def own():
        for _ in range(5):
            d.mocap_pos[:] = pos
            d.mocap_quat[:] = quat
            mujoco.mj_step(m, d)

    def theirs():
        mujoco.mj_getState(m, other, state, spec)
        runner.rollout(m, other, state[None], control, control_spec=control_spec,
                       initial_warmstart=other.qacc_warmstart[None].copy())
    own()
    theirs()
    if not np.array_equal(d.qpos, other.qpos):
        raise SystemExit('mujoco.rollout did not give the loop\'s state to the bit')
    times_us = []
    for fn in (own, theirs):
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        times_us.append((time.perf_counter() - t0) / repeats * 1e6)
    runner.close()
    return times_us[0], times_us[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--rollouts', type=int, default=8, help='rollouts per way (default 8)')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                        help='threads or processes (default: one per core)')
    args = parser.parse_args(argv)
    import mujoco
    n, workers = args.rollouts, args.workers
    print(f'{n} rollouts of the holding path (7 s simulated, wound twice, bladed object and '
          f'fork), {os.cpu_count()} cores, {workers} workers, mujoco {mujoco.__version__}')
    print('| nodes, time step | one by one (rollouts/s) | threads (rollouts/s, ratio) | '
          'processes (rollouts/s, ratio) | 5 steps: own loop / mujoco.rollout (us) |')
    print('|---|---|---|---|---|')
    for nodes, dt in RESOLUTIONS:
        job = [(nodes, dt)] * n
        _path()
        ways = {'one by one': [], 'threads': [], 'processes': []}
        ref = None
        with ThreadPoolExecutor(workers) as threads, ProcessPoolExecutor(workers) as procs:
            # the workers started, and their path computed, before the clock
            list(procs.map(_path_len, range(workers)))
            run = {'one by one': lambda: [rollout(*a) for a in job],
                   'threads': lambda: list(threads.map(lambda a: rollout(*a), job)),
                   'processes': lambda: list(procs.map(rollout, *zip(*job)))}
            # the ways interleaved, each twice, the faster kept: this machine's speed wanders
            for _ in range(2):
                for name, fn in run.items():
                    wall, bands = _timed(fn)
                    ways[name].append(wall)
                    ref = bands if ref is None else ref
                    if not all(np.array_equal(a, b) for a, b in zip(ref, bands)):
                        raise SystemExit(f'{name}: a band differs from the one-by-one rollout')
        serial, threads_s, procs_s = (min(ways[k]) for k in ways)
        own_us, theirs_us = chunk_rollout(nodes, dt)
        print(f'| {nodes}, {dt * 1e3:g} ms | {n / serial:.2f} | {n / threads_s:.2f}, '
              f'{serial / threads_s:.2f}x | {n / procs_s:.2f}, {serial / procs_s:.2f}x | '
              f'{own_us:.0f} / {theirs_us:.0f} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
