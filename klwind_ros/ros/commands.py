"""The planner's command interfaces: one right-arm position command, four message types.

| interface | message | default topic |
|---|---|---|
| ``joint_state`` | sensor_msgs/JointState (names + positions; the mock) | /robot/limb/right/joint_command |
| ``baxter`` | baxter_core_msgs/JointCommand, POSITION_MODE (the robot's bridge) | /robot/limb/right/joint_command |
| ``float64_array`` | std_msgs/Float64MultiArray (ros2_control forward_command_controller) | /forward_position_controller/commands |
| ``trajectory`` | trajectory_msgs/JointTrajectory, one point one tick ahead | /joint_trajectory_controller/joint_trajectory |

A new interface is one entry in :data:`INTERFACES` and one branch in
:meth:`CommandPublisher.message`.
"""  # noqa: E501
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration, Time
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .. import topics
from ..core.robot.joints import RIGHT_ARM
from .nodeutil import ConfigError

INTERFACES = {
    'joint_state': topics.RIGHT_JOINT_COMMAND,
    'baxter': topics.RIGHT_JOINT_COMMAND,
    'float64_array': topics.FORWARD_POSITION_COMMANDS,
    'trajectory': topics.JOINT_TRAJECTORY,
}
#: each interface's message type, as the ROS graph names it
INTERFACE_TYPES = {
    'joint_state': 'sensor_msgs/msg/JointState',
    'baxter': 'baxter_core_msgs/msg/JointCommand',
    'float64_array': 'std_msgs/msg/Float64MultiArray',
    'trajectory': 'trajectory_msgs/msg/JointTrajectory',
}
POSITION_MODE = 1
#: the Baxter bridge subscribes RELIABLE, depth 10
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


class CommandPublisher:
    """Publishes right-arm position commands (7,), rad, as the chosen interface's message."""

    def __init__(self, node: Node, interface: str, topic: str = '', rate_hz: float = 100.0):
        if interface not in INTERFACES:
            raise ConfigError(f'parameter command_interface: {interface!r} is not one of '
                              f'{list(INTERFACES)}')
        self.interface = interface
        self.topic = topic or INTERFACES[interface]
        self._tick_ns = int(1e9 / rate_hz)
        if interface == 'baxter':
            try:
                from baxter_core_msgs.msg import JointCommand
            except ImportError as exc:
                raise ConfigError('parameter command_interface: baxter needs the '
                                  f'baxter_core_msgs package, which is not importable ({exc})'
                                  ) from None
            self.msg_type = JointCommand
        elif interface == 'float64_array':
            self.msg_type = Float64MultiArray
        elif interface == 'trajectory':
            from trajectory_msgs.msg import JointTrajectory
            self.msg_type = JointTrajectory
        else:
            self.msg_type = JointState
        self._pub = node.create_publisher(self.msg_type, self.topic, COMMAND_QOS)
        self.published = 0

    @property
    def publisher(self):
        """The rclpy publisher (for its owner to destroy, or to count subscribers)."""
        return self._pub

    def message(self, command: np.ndarray, stamp: Time):
        values = [float(v) for v in command]
        if self.interface == 'float64_array':
            return Float64MultiArray(data=values)
        if self.interface == 'trajectory':
            from trajectory_msgs.msg import JointTrajectoryPoint
            msg = self.msg_type(joint_names=list(RIGHT_ARM))
            msg.points = [JointTrajectoryPoint(
                positions=values, time_from_start=Duration(sec=0, nanosec=self._tick_ns))]
            return msg
        if self.interface == 'baxter':
            return self.msg_type(mode=POSITION_MODE, command=values, names=list(RIGHT_ARM))
        msg = JointState(name=list(RIGHT_ARM), position=values)
        msg.header.stamp = stamp
        return msg

    def publish(self, command: np.ndarray, stamp: Time) -> None:
        self._pub.publish(self.message(command, stamp))
        self.published += 1
