"""The planner as a managed node (issue 34): an operator configures, arms and disarms it
through the standard lifecycle services, and nobody loosens its limits at run time."""
import time

import numpy as np
import pytest

from klwind_ros.core.control.config import PlannerConfig
from klwind_ros.core.control.executor import CommandLimiter
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.files import load_poses

from conftest import DEMOS, train

TICK_S = 0.01


@pytest.fixture(scope='module')
def managed_model(tmp_path_factory):
    return train(tmp_path_factory.mktemp('managed') / 'm.npz', 120, 2, seed=4, demos=DEMOS[:5])


class Operator:
    """The lifecycle services' client and a robot: joint states out, commands in."""

    def __init__(self):
        import rclpy
        from lifecycle_msgs.srv import ChangeState, GetState

        from test_planner import FakeRobot
        self.rclpy = rclpy
        self.robot = FakeRobot()
        node = self.robot.node
        self.change = node.create_client(ChangeState, '/planner/change_state')
        self.get = node.create_client(GetState, '/planner/get_state')
        self.ChangeState, self.GetState = ChangeState, GetState

    def call(self, client, request, timeout=30.0):
        assert client.wait_for_service(timeout_sec=timeout), 'no lifecycle service'
        future = client.call_async(request)
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            self.robot.spin(0.01)
        assert future.done(), 'the lifecycle service did not answer'
        return future.result()

    def state(self, timeout: float = 30.0) -> str:
        return self.call(self.get, self.GetState.Request(), timeout).current_state.label

    def transition(self, label: str) -> bool:
        from lifecycle_msgs.msg import Transition
        return self.call(self.change, self.ChangeState.Request(
            transition=Transition(label=label))).success


def test_configured_not_active_publishes_nothing_then_arms_and_disarms(managed_model, nodes,
                                                                      rclpy_context):
    """autostart false: unconfigured, then configured (inactive): no command while joint
    states flow; activate: the first command within one velocity-limited step of the
    measured pose; deactivate: no command after the answer (within a tick); a second
    activate after the arm was moved: again from the measured pose."""
    from test_arm_after_pause import FollowingArm
    limits = BaxterKinematics().arm_limits('right')
    step = CommandLimiter(limits, PlannerConfig().velocity_scale, TICK_S).step_rad
    poses = load_poses()
    op = Operator()
    robot = op.robot
    arm = FollowingArm(robot, poses['start_right'], poses['left_hold'])
    planner = nodes('planner', {'model': str(managed_model), 'windings': 1, 'H_ref': 0.30,
                                'autostart': False})
    try:
        assert op.state() == 'unconfigured'
        assert op.transition('configure')
        assert op.state() == 'inactive'
        assert 'policy solved' in planner.output
        deadline = time.monotonic() + 30          # the command topic matched both ways
        while robot.node.count_publishers('/robot/limb/right/joint_command') < 1 and \
                time.monotonic() < deadline:
            robot.spin(0.05)
        arm.stream(1.5)
        assert robot.commands == [], 'commands while inactive'
        arm.move([0.2, 0, 0, -0.2, 0, 0, 0.3])            # moved while disarmed
        arm.stream(0.3, follow=False)
        t0 = time.monotonic()
        assert op.transition('activate')
        first = arm.first_command_after(t0)
        assert np.all(np.abs(first - arm.q) <= step + 1e-6), np.abs(first - arm.q)
        arm.stream(1.0)
        assert len(robot.commands) > 30
        assert op.transition('deactivate')
        answered = time.monotonic()
        arm.stream(1.0, follow=False)
        late = [t for t, _ in robot.commands if t > answered + 0.05]
        assert late == [], f'{len(late)} commands after deactivate'
        assert op.state() == 'inactive'
        arm.move([-0.3, 0, 0, 0.0, 0, 0, -0.4])           # moved by hand
        arm.stream(0.3, follow=False)
        t1 = time.monotonic()
        assert op.transition('activate')
        first = arm.first_command_after(t1)
        assert np.all(np.abs(first - arm.q) <= step + 1e-6), np.abs(first - arm.q)
        assert op.transition('deactivate') and op.transition('cleanup')
        assert op.state() == 'unconfigured'
    finally:
        robot.close()


def test_a_model_that_does_not_load_leaves_it_unconfigured_with_the_reason(nodes, tmp_path,
                                                                         rclpy_context):
    """configure with a missing model fails, says why, and the node stays (unconfigured)."""
    op = Operator()
    planner = nodes('planner', {'model': str(tmp_path / 'nope.npz'), 'autostart': False})
    try:
        assert op.state() == 'unconfigured'
        assert not op.transition('configure')
        assert op.state() == 'unconfigured'
        assert planner.wait_for_output('not configured: parameter model:', 5)
        assert 'no such model file' in planner.output
        assert planner.proc.poll() is None
    finally:
        op.robot.close()


def test_the_arms_limits_are_fixed_at_start(managed_model, nodes, rclpy_context):
    """A run-time change of velocity_scale (0.5 -> 1.0) or stale_timeout_s is refused with one
    line naming it, and the commands keep the old speed limit."""
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from test_arm_after_pause import FollowingArm
    limits = BaxterKinematics().arm_limits('right')
    step = CommandLimiter(limits, 0.5, TICK_S).step_rad
    poses = load_poses()
    op = Operator()
    robot = op.robot
    arm = FollowingArm(robot, poses['start_right'], poses['left_hold'])
    nodes('planner', {'model': str(managed_model), 'windings': 1, 'H_ref': 0.30,
                      'velocity_scale': 0.5})
    try:
        # autostart: armed at start. The node answers only once its configure and activate
        # are done (the policy solved, its compiled kernels loaded); in a fresh clone on a
        # loaded host that once took over 30 s (not traced further), so it gets longer
        assert op.state(timeout=180.0) == 'active'
        client = robot.node.create_client(SetParameters, '/planner/set_parameters')
        for name, value in (('velocity_scale', 1.0), ('stale_timeout_s', 5.0)):
            result = op.call(client, SetParameters.Request(parameters=[Parameter(
                name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                double_value=value))]))
            assert not result.results[0].successful
            assert name in result.results[0].reason and 'read-only' in result.results[0].reason
        t0 = time.monotonic()
        arm.first_command_after(t0, 30)
        arm.stream(1.5)                                    # the arm follows its commands
        cmds = np.array([c for t, c in robot.commands if t > t0])
        assert len(cmds) >= 100
        assert np.all(np.abs(np.diff(cmds, axis=0)) <= step + 1e-9)
    finally:
        robot.close()
