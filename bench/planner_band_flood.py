"""The planner's command rate while its band topic carries huge polygons (issue 31).

  .venv/bin/python bench/planner_band_flood.py MODEL.npz [--seconds 5] [--vertices 10000]

The planner node runs in its own process against joint states published from this one at
100 Hz (the arm held still at the demonstrations' start). Three conditions in one run, each
for ``--seconds``: no band; a sane band (50 vertices at 10 Hz, used for the GLI feedback);
a huge band (``--vertices`` at 10 Hz, refused by ``band_max_vertices``). It prints the
commands per second heard in each and the ratio to the first. The refusal is decided from
the message's vertex count before its vertices are read, so the huge band costs the planner
only the message's deserialisation by rclpy.
"""
from __future__ import annotations

import argparse
import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('model', type=Path)
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--vertices', type=int, default=10000)
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(60 + os.getpid() % 30))
    log_dir = tempfile.mkdtemp(prefix='klwind_flood_')
    atexit.register(shutil.rmtree, log_dir, ignore_errors=True)
    os.environ.setdefault('ROS_LOG_DIR', log_dir)
    import rclpy
    from geometry_msgs.msg import Point32, PolygonStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, LEFT_ARM, RIGHT_ARM
    from klwind_ros.files import load_poses

    poses = load_poses()
    index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
    position = np.zeros(17)
    position[[index[n] for n in RIGHT_ARM]] = poses['start_right']
    position[[index[n] for n in LEFT_ARM]] = poses['left_hold']
    state = JointState(name=list(BAXTER_JOINT_STATE_NAMES), position=position.tolist(),
                       velocity=[0.0] * 17)

    def band(n):
        msg = PolygonStamped()
        msg.header.frame_id = 'base'
        angle = np.linspace(0, 2 * np.pi, n, endpoint=False)
        msg.polygon.points = [Point32(x=float(0.7 + 0.1 * np.cos(a)), y=float(0.1 * np.sin(a)),
                                      z=0.1) for a in angle]
        return msg

    rclpy.init()
    node = rclpy.create_node('band_flood')
    joint_pub = node.create_publisher(JointState, '/robot/joint_states', 10)
    band_pub = node.create_publisher(PolygonStamped, '/klwind/band', 10)
    heard = []
    node.create_subscription(JointState, '/robot/limb/right/joint_command',
                             lambda m: heard.append(time.monotonic()),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    planner = subprocess.Popen(
        [sys.executable, '-m', 'klwind_ros.planner', '--ros-args', '-p',
         f'model:={args.model}', '-p', 'windings:=1', '-p', 'H_ref:=0.30', '-p',
         'horizon:=100000'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def run(seconds, polygon):
        start = time.monotonic()
        next_band = start
        n0 = len(heard)
        while time.monotonic() < start + seconds:
            joint_pub.publish(state)
            if polygon is not None and time.monotonic() >= next_band:
                band_pub.publish(polygon)
                next_band += 0.1
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.002)
        return (len(heard) - n0) / seconds

    try:
        deadline = time.monotonic() + 120
        while not heard and time.monotonic() < deadline:       # the solve and discovery
            run(0.2, None)
        if not heard:
            print('error: the planner never commanded', file=sys.stderr)
            return 1
        run(1.0, None)
        sane, huge = band(50), band(args.vertices)
        rows = [('no band', run(args.seconds, None)),
                ('50 vertices at 10 Hz (used)', run(args.seconds, sane)),
                (f'{args.vertices} vertices at 10 Hz (refused)', run(args.seconds, huge))]
    finally:
        planner.terminate()
        planner.wait(10)
        node.destroy_node()
        rclpy.try_shutdown()
    base = rows[0][1]
    print('| band topic | commands/s | ratio to no band |\n|---|---|---|')
    for name, rate in rows:
        print(f'| {name} | {rate:.1f} | {rate / base:.3f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
