"""Planner timing: the solve, control tick, and tick jitter over DDS.

  .venv/bin/python bench/planner_timing.py MODEL.npz [--seconds 10]

1. Solve: Controller.retarget with the planner's defaults (best of 3): the backward pass
   and, with the hand-distance shift, the policy's expected end (bench/kl_backward.py
   times the backward pass alone).
2. Control tick: Controller.tick (check, belief filter, command, limiter), the planner's work
   per tick, on 1000 observations of a demonstration (percentiles).
3. Jitter: mock_baxter (servo) and the planner node run for ``--seconds`` in their own
   processes; the intervals between the planner's commands as received by a subscriber in
   this process (100 Hz nominal; DDS delivery included).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.control.config import PlannerConfig  # noqa: E402
from klwind_ros.core.control.controller import Controller  # noqa: E402
from klwind_ros.core.robot.joints import RIGHT_ARM  # noqa: E402
from klwind_ros.data import bagio, model_file  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('model', type=Path)
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                        help='planner settings changed from the defaults (e.g. '
                        'filter_sd_rad=0), for the solve and the tick')
    args = parser.parse_args()
    from klwind_ros.data.cli import parse_settings
    model = model_file.load(args.model)
    k, nnz = model.n_states, model.hmm.transmat_.nnz
    rate = float(model.header['rate_hz'])
    # the planner's defaults, their tick settings kept in seconds at the model's rate
    config = PlannerConfig(windings=2, H_ref=0.35, **parse_settings(args.set)).scaled_to(rate)
    if rate > 100.0:            # as the main job runs a faster model: controlled at 100 Hz
        config = config.replace(control_rate_hz=100.0)
    controller = Controller(model, config)
    solve_s = min(_timed(lambda: controller.retarget(config)) for _ in range(3))

    demo = bagio.read_joint_states(REPO / 'bags' / 'demo_00', RIGHT_ARM)
    obs = np.hstack([demo.position, demo.velocity])[::int(round(1000 / rate))][:1000]
    ticks = []
    for y in obs:
        t0 = time.perf_counter()
        controller.tick(y[:7], y[7:], 2.0)
        ticks.append(time.perf_counter() - t0)
    ticks = np.array(ticks[1:]) * 1e3
    p50, p99, worst = np.percentile(ticks, 50), np.percentile(ticks, 99), ticks.max()

    ticks_params = {n: getattr(config, n) for n in ('horizon', 'settle_ticks', 'lookahead',
                                                     'control_rate_hz')}
    intervals = _jitter(args.model, args.seconds, ticks_params)
    print(f'planner timing, K = {k}, {nnz} transitions, {rate:g} Hz, T = {config.horizon}, '
          f'settle {config.settle_ticks}, lookahead {config.lookahead}, {os.cpu_count()} cores')
    print('| measure | value | target |')
    print('|---|---|---|')
    print(f'| solve, Controller.retarget (K = {k}, T = {config.horizon}) | {solve_s:.3f} s | '
          '<= 1 s |')
    print(f'| control tick (Controller.tick) p50 / p99 / max | {p50:.2f} / {p99:.2f} / '
          f'{worst:.2f} ms | p99 <= 0.5 ms |')
    if len(intervals):
        iv = intervals * 1e3
        print(f'| command interval at {controller.tick_hz:g} Hz over {args.seconds:g} s: mean / '
              f'std / p1 / p99 / max | {iv.mean():.2f} / {iv.std():.2f} / '
              f'{np.percentile(iv, 1):.2f} / {np.percentile(iv, 99):.2f} / {iv.max():.2f} ms '
              f'({len(iv)} intervals) | - |')
    return 0


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _jitter(model: Path, seconds: float, params: dict) -> np.ndarray:
    import tempfile

    with tempfile.TemporaryDirectory(prefix='klwind_bench_') as work:
        return _jitter_in(model, seconds, params, Path(work))


def _jitter_in(model: Path, seconds: float, params: dict, work: Path) -> np.ndarray:
    from klwind_ros.job.processes import node_env, start_node
    (work / 'ros_log').mkdir()
    env = node_env(None, work / 'ros_log')
    os.environ['ROS_DOMAIN_ID'] = env['ROS_DOMAIN_ID']
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    start = bagio.read_joint_states(REPO / 'bags' / 'demo_00', RIGHT_ARM).position[0].tolist()
    mock = start_node('mock_baxter', {'mode': 'servo', 'initial_right': start},
                      work / 'mock.log', env)
    planner = start_node('planner', {'model': str(model), 'windings': 2, **params},
                         work / 'planner.log', env)
    rclpy.init()
    node = rclpy.create_node('jitter_listener')
    arrivals = []
    node.create_subscription(JointState, '/robot/limb/right/joint_command',
                             lambda m: arrivals.append(time.perf_counter()),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    try:
        deadline = time.monotonic() + 60
        while not arrivals and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        arrivals.clear()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.005)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        planner.terminate()
        mock.terminate()
        planner.wait()
        mock.wait()
    return np.diff(arrivals)


if __name__ == '__main__':
    raise SystemExit(main())
