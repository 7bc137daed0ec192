"""A real arm after a pause (issue 31): the commands start again from where the arm is.

The planner node's own callbacks are driven in this process with a clock of the test's, so
that pauses of seconds cost nothing; the DDS test then shows the same over the wire.
"""
import time

import numpy as np
import pytest

from klwind_ros.core.control.config import PlannerConfig
from klwind_ros.core.control.executor import CommandLimiter
from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, LEFT_ARM, RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.files import load_poses

from conftest import DEMOS, train

TICK_S = 0.01
#: the servo the test arm is: a first-order lag of the mock's time constant, per tick
FOLLOW = 1.0 - np.exp(-TICK_S / 0.05)


class Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def _message(q, left, kind, rng):
    """A joint state of the 17 names, broken as ``kind`` says."""
    from sensor_msgs.msg import JointState
    index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
    pos = np.zeros(17)
    pos[[index[n] for n in RIGHT_ARM]] = q
    pos[[index[n] for n in LEFT_ARM]] = left
    names = list(BAXTER_JOINT_STATE_NAMES)
    position, velocity = pos.tolist(), [0.0] * 17
    if kind == 'empty':                       # velocities only: no position at all
        position = []
    elif kind == 'nan':
        position[index[RIGHT_ARM[rng.integers(7)]]] = float('nan')
    elif kind == 'duplicate':                 # a right-arm joint listed twice, two values
        j = RIGHT_ARM[rng.integers(7)]
        names.append(j)
        position.append(position[index[j]] + 0.3)
        velocity.append(0.0)
    elif kind == 'no_right':
        keep = [i for i, n in enumerate(names) if n not in RIGHT_ARM]
        names = [names[i] for i in keep]
        position = [position[i] for i in keep]
        velocity = [velocity[i] for i in keep]
    return JointState(name=names, position=position, velocity=velocity)


def _planner_in_process(model, monkeypatch):
    """The planner node in this process on the test's clock: (node, commands sent, clock)."""
    from rclpy.parameter import Parameter

    from klwind_ros import planner as planner_module
    clock = Clock()
    monkeypatch.setattr(planner_module.time, 'monotonic', clock)
    node = planner_module.Planner(parameter_overrides=[
        Parameter('model', value=str(model)), Parameter('windings', value=1),
        Parameter('H_ref', value=0.30)])
    sent = []
    node.commands.publish = lambda command, stamp: sent.append(np.array(command))
    return node, sent, clock


@pytest.fixture(scope='module')
def pause_model(tmp_path_factory):
    return train(tmp_path_factory.mktemp('pause') / 'm.npz', 120, 2, seed=3, demos=DEMOS[:5])


@pytest.mark.parametrize('seed', [1, 2, 3])
def test_commands_stay_by_the_measured_pose_through_pauses_jumps_and_broken_states(
        pause_model, rclpy_context, monkeypatch, seed):
    """Random streams of joint states with pauses (no messages for 0.3 to 10 s), jumps (the
    arm moved by hand while the planner held or streamed), and empty, NaN, duplicated and
    right-arm-less messages, into the planner node's callbacks: every command is finite,
    inside the URDF limits and within the lag bound plus one step of the latest trusted
    measured pose; the first command after a pause or a jump is within one velocity-limited
    step of the measured pose; broken messages never keep the commands going; and an arm
    that follows its commands never triggers a restart."""
    node, sent, clock = _planner_in_process(pause_model, monkeypatch)
    try:
        config = node.controller.config
        limits = BaxterKinematics().arm_limits('right')
        limiter = CommandLimiter(limits, config.velocity_scale, TICK_S, config.servo_lag_s,
                                 config.servo_lag_margin_rad)
        step, bound = limiter.step_rad, limiter.lag_bound_rad
        poses = load_poses()
        left = np.array(poses['left_hold'])
        rng = np.random.default_rng(seed)
        q = np.array(poses['start_right'], dtype=float)
        trusted = None               # the latest trusted measured pose
        last_trusted_s = None
        expect_restart = True        # the first command starts from the measured pose
        checked_restarts = jumps = broken_ticks = 0
        for tick in range(1500):
            r = rng.random()
            if r < 0.01:                                          # a pause
                clock.now += rng.uniform(0.3, 10.0)
                n = len(sent)
                node._on_control_tick()
                assert len(sent) == n, 'a command while joint states are stale'
                q = limits.clip(q + rng.uniform(-0.5, 0.5, 7) * (rng.random(7) < 0.5))
                expect_restart = True
                kind = 'good'
            elif r < 0.02:                                        # moved by hand, streaming
                q = limits.clip(q + rng.choice([-1, 1], 7) * rng.uniform(0.4, 0.6, 7)
                                * (rng.random(7) < 0.4))
                if trusted is not None and np.any(np.abs(q - trusted) > bound + step):
                    expect_restart = True
                    jumps += 1
                kind = 'good'
            elif r < 0.12:
                kind = ('empty', 'nan', 'duplicate', 'no_right')[rng.integers(4)]
            else:
                kind = 'good'
            clock.now += TICK_S
            node._on_joint_state(_message(q, left, kind, rng))
            if kind == 'good':
                trusted, last_trusted_s = q.copy(), clock.now
            n = len(sent)
            node._on_control_tick()
            if len(sent) == n:
                continue
            command = sent[-1]
            stale = last_trusted_s is None or \
                clock.now - last_trusted_s > config.stale_timeout_s
            assert not stale, f'tick {tick}: a command from a stale pose'
            if kind != 'good':
                broken_ticks += 1
            assert np.all(np.isfinite(command)), tick
            assert limits.contains(command), tick
            near = limits.clip(trusted)
            assert np.all(np.abs(command - near) <= bound + step + 1e-9), tick
            if expect_restart:
                assert np.all(np.abs(command - near) <= step + 1e-9), \
                    f'tick {tick}: {np.abs(command - near).max():.3f} rad from the measured pose'
                checked_restarts += 1
                expect_restart = False
            # the arm: a servo that follows the command
            q = limits.clip(q + FOLLOW * (command - q))
        assert checked_restarts >= 10 and jumps >= 3 and broken_ticks > 20
        # the restarts counted are the jumps, not the arm that followed
        assert node.controller.lag_restarts_ == jumps
    finally:
        node.destroy_node()


def test_a_duplicated_joint_name_is_refused_and_does_not_count_as_fresh(pause_model,
                                                                       rclpy_context,
                                                                       monkeypatch):
    """Only joint states with every right-arm position, each name once, keep the commands
    going: a stream of empty or duplicated messages is stale after stale_timeout_s."""
    node, sent, clock = _planner_in_process(pause_model, monkeypatch)
    rng = np.random.default_rng(0)
    poses = load_poses()
    try:
        q, left = np.array(poses['start_right']), np.array(poses['left_hold'])
        node._on_joint_state(_message(q, left, 'good', rng))
        node._on_control_tick()
        assert len(sent) == 1
        before = node.merger.positions(RIGHT_ARM).copy()
        for kind in ('empty', 'duplicate'):
            for _ in range(30):                              # 0.3 s of nothing trusted
                clock.now += TICK_S
                node._on_joint_state(_message(q + 0.2, left, kind, rng))
                node._on_control_tick()
        assert len(sent) <= 1 + int(PlannerConfig().stale_timeout_s / TICK_S) + 1
        # the duplicated message was not merged (its other joints neither)
        np.testing.assert_array_equal(node.merger.positions(RIGHT_ARM), before)
    finally:
        node.destroy_node()


class FollowingArm:
    """A DDS test's arm: joint states out every tick from the test's robot node, following
    the planner's last command as a servo of the mock's time constant does."""

    def __init__(self, robot, q, left):
        self.robot, self.q, self.left = robot, np.array(q, dtype=float), np.array(left)
        self.limits = BaxterKinematics().arm_limits('right')

    def move(self, offset) -> None:
        """Moved by hand: the next joint states say so."""
        self.q = self.limits.clip(self.q + np.asarray(offset, dtype=float))

    def stream(self, seconds: float, follow: bool = True) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if follow and self.robot.commands:
                self.q = self.limits.clip(self.q + FOLLOW * (self.robot.commands[-1][1] - self.q))
            self.robot.publish(self.q, self.left)
            self.robot.spin(TICK_S)

    def first_command_after(self, t0: float, timeout: float = 20.0) -> np.ndarray:
        """The first command received after ``t0``, the arm standing meanwhile."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            after = [c for t, c in self.robot.commands if t > t0]
            if after:
                return after[0]
            self.robot.publish(self.q, self.left)
            self.robot.spin(TICK_S)
        raise AssertionError(f'no command within {timeout} s')


def test_a_paused_and_hand_moved_arm_gets_its_first_command_next_to_it(pause_model, nodes,
                                                                       rclpy_context):
    """Over DDS: the arm follows the planner's commands, the joint states stop for 1 s, the
    arm is found 0.5 rad away (moved by hand in zero-g mode): the first command after the
    pause is within one velocity-limited step of the measured pose, not the last command
    before it. The same for a hand-moved arm while the joint states keep coming."""
    from test_planner import FakeRobot
    limits = BaxterKinematics().arm_limits('right')
    step = CommandLimiter(limits, PlannerConfig().velocity_scale, TICK_S).step_rad
    poses = load_poses()
    robot = FakeRobot()
    arm = FollowingArm(robot, poses['start_right'], poses['left_hold'])
    planner = nodes('planner', {'model': str(pause_model), 'windings': 1, 'H_ref': 0.30})
    moved = np.array([0.5, 0.0, 0.0, -0.5, 0.0, 0.0, 0.5])
    try:
        assert planner.wait_for_output('policy solved', 30)
        arm.first_command_after(0.0, 30)                             # discovery
        arm.stream(1.0)
        before = robot.commands[-1][1]
        robot.spin(1.0)                                   # the joint states stop
        assert planner.wait_for_output('joint states are stale', 5)
        arm.move(moved)
        first = arm.first_command_after(time.monotonic())
        assert np.all(np.abs(first - arm.q) <= step + 1e-6), np.abs(first - arm.q)
        assert np.abs(first - before).max() > 0.4           # not where it left off
        arm.stream(1.0)
        last = robot.commands[-1][1]
        arm.move(-moved)                                  # moved by hand while streaming
        jumped = time.monotonic()
        # commands computed before the new joint state arrived continue from ``last`` one
        # step a tick; the first that leaves that path must start from the measured pose
        end = time.monotonic() + 10
        left_path = None
        while left_path is None and time.monotonic() < end:
            arm.stream(TICK_S, follow=False)
            after = [c for t, c in robot.commands if t > jumped]
            left_path = next((c for k, c in enumerate(after)
                              if np.any(np.abs(c - last) > (k + 2) * step)), None)
        assert left_path is not None, 'the commands never left their path'
        assert np.all(np.abs(left_path - arm.q) <= step + 1e-6), np.abs(left_path - arm.q)
        assert planner.wait_for_output('further from the last command than it can lag', 5)
    finally:
        robot.close()
