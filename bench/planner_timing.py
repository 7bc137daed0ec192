"""Planner timing: backward pass, control tick, and tick jitter over DDS.

  .venv/bin/python bench/planner_timing.py MODEL.npz [--seconds 10]

1. Backward pass: klcontrol.solve at the model's K and T = 1000 (best of 3).
2. Control tick: LatentExecutor.update + command + CommandLimiter, the planner's work per tick,
   on 1000 observations of a demonstration (percentiles).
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

from klwind_ros import bagio, model_file  # noqa: E402
from klwind_ros.core.executor import CommandLimiter, LatentExecutor  # noqa: E402
from klwind_ros.core.joints import RIGHT_ARM  # noqa: E402
from klwind_ros.core.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.core.klcontrol import quadratic_costs, solve  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('model', type=Path)
    parser.add_argument('--seconds', type=float, default=10.0)
    args = parser.parse_args()
    model = model_file.load(args.model)
    k, nnz = model.n_states, model.hmm.transmat_.nnz
    q, g = quadratic_costs(model.state_hand_distance_m, model.state_gli, 0.35,
                           model.levels['double'], 50.0, 200.0)
    solve_s = min(_timed(lambda: solve(model.hmm.transmat_, q, g, 1000)) for _ in range(3))
    policy = solve(model.hmm.transmat_, q, g, 1000)

    demo = bagio.read_joint_states(REPO / 'bags' / 'demo_00', RIGHT_ARM)
    obs = np.hstack([demo.position, demo.velocity])[::10][:1000]
    ex = LatentExecutor(model.hmm, policy, 15, model.state_gli, 0.1)
    limiter = CommandLimiter(BaxterKinematics().arm_limits('right'), 0.5, 0.01)
    limiter.start(obs[0, :7])
    ticks = []
    for y in obs:
        t0 = time.perf_counter()
        ex.update(y, 2.0)
        limiter(ex.command())
        ticks.append(time.perf_counter() - t0)
    ticks = np.array(ticks[1:]) * 1e3
    p50, p99, worst = np.percentile(ticks, 50), np.percentile(ticks, 99), ticks.max()

    intervals = _jitter(args.model, args.seconds)
    print(f'planner timing, K = {k}, {nnz} transitions, T = 1000, {os.cpu_count()} cores')
    print('| measure | value | target |')
    print('|---|---|---|')
    print(f'| backward pass (K = {k}, T = 1000) | {solve_s:.3f} s | <= 1 s |')
    print(f'| control tick p50 / p99 / max | {p50:.2f} / {p99:.2f} / {worst:.2f} ms '
          '| p99 <= 2 ms |')
    if len(intervals):
        iv = intervals * 1e3
        print(f'| command interval at 100 Hz over {args.seconds:g} s: mean / std / p1 / p99 / '
              f'max | {iv.mean():.2f} / {iv.std():.2f} / {np.percentile(iv, 1):.2f} / '
              f'{np.percentile(iv, 99):.2f} / {iv.max():.2f} ms ({len(iv)} intervals) | - |')
    return 0


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _jitter(model: Path, seconds: float) -> np.ndarray:
    import tempfile
    from klwind_ros.processes import node_env, start_node
    env = node_env(None, Path(tempfile.mkdtemp(prefix='klwind_bench_log_')))
    os.environ['ROS_DOMAIN_ID'] = env['ROS_DOMAIN_ID']
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    log = Path(tempfile.mkdtemp(prefix='klwind_bench_'))
    start = bagio.read_joint_states(REPO / 'bags' / 'demo_00', RIGHT_ARM).position[0].tolist()
    mock = start_node('mock_baxter', {'mode': 'servo', 'initial_right': start},
                      log / 'mock.log', env)
    planner = start_node('planner', {'model': str(model), 'windings': 2}, log / 'planner.log',
                         env)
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
