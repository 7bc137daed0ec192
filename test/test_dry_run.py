"""A dry run of the planner against a live robot (issue 37, item 4): its commands go to a topic
that nothing executes, so the arm stays where it is while the planner computes from its
measured pose, as the README's real-robot guide has it."""
import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from klwind_ros.core.robot.joints import RIGHT_ARM

DRY_TOPIC = '/klwind/dry_run/joint_command'


def test_the_planner_on_a_dry_topic_commands_and_the_arm_stays(nodes, small_model,
                                                                rclpy_context):
    import rclpy
    mock = nodes('mock_baxter', {})
    assert mock.wait_for_output('servo', 30), mock.output
    planner = nodes('planner', {'model': str(small_model), 'windings': 1, 'H_ref': 0.30,
                                'command_topic': DRY_TOPIC})
    node = rclpy.create_node('dry_run_listener')
    commands, arm = [], []
    node.create_subscription(JointState, DRY_TOPIC, lambda m: commands.append(
        np.array(m.position)), QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))

    def on_state(msg):
        if set(RIGHT_ARM) <= set(msg.name):
            pos = dict(zip(msg.name, msg.position))
            arm.append(np.array([pos[n] for n in RIGHT_ARM]))
    node.create_subscription(JointState, '/robot/joint_states', on_state,
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(commands) < 300:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert len(commands) >= 300, planner.output
        moved = np.abs(np.array(commands) - commands[0]).max()
        # a planner that does not plan commands the measured pose: exactly 0 from the
        # noise-free mock. How far the plan gets in 300 ticks of a dry run depends on how the
        # band polygons and joint states interleave with its ticks (the belief filter takes
        # both): 0.005 to 0.026 rad over 18 runs on 2026-12-24 (the expected pose as the
        # command), 0.0013 to 0.012 over 9 later (the precision-weighted one: the arm
        # stands, and so does the belief), so the bound is well below both and above 0
        assert moved > 1e-4, 'the planner did not plan a motion'     # it does compute
        start = len(arm)
        while time.monotonic() < deadline and len(arm) < start + 100:
            rclpy.spin_once(node, timeout_sec=0.05)
        drift = np.abs(np.array(arm) - arm[0]).max()
        assert drift < 1e-9, f'the arm moved {drift} rad on a dry run'
    finally:
        node.destroy_node()
