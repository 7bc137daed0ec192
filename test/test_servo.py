"""The arm servo model (core): lag, velocity limits, position limits, clamping."""
import numpy as np
import pytest

from klwind_ros.core.robot.arm import ArmServo
from klwind_ros.core.robot.joints import NEUTRAL_ARM, RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics


@pytest.fixture(scope='module')
def limits():
    return BaxterKinematics().arm_limits('right')


@pytest.mark.parametrize('dt', [0.001, 0.01, 0.05])
def test_step_command_respects_velocity_and_reaches_target(limits, dt):
    servo = ArmServo(limits, NEUTRAL_ARM, time_constant_s=0.05, velocity_scale=0.5)
    target = np.array(NEUTRAL_ARM) + [0.8, -0.5, 1.0, 0.6, -2.0, 0.5, 2.5]
    assert servo.set_target(RIGHT_ARM, target) is None
    q_prev = servo.q.copy()
    for _ in range(int(6.0 / dt)):
        q = servo.step(dt).copy()
        assert np.all(np.abs(q - q_prev) <= 0.5 * limits.velocity * dt + 1e-12)
        assert np.all(limits.contains(q))
        q_prev = q
    np.testing.assert_allclose(servo.q, target, atol=1e-3)


def test_out_of_limit_command_is_clamped_and_reported(limits):
    servo = ArmServo(limits, NEUTRAL_ARM)
    report = servo.set_target(['right_s0', 'right_e1'], [5.0, -1.0])
    assert report.joints == ('right_s0', 'right_e1')
    np.testing.assert_allclose(report.clamped, [limits.upper[0], limits.lower[3]])
    for _ in range(5000):
        servo.step(0.01)
    assert limits.contains(servo.q)
    assert servo.q[0] == pytest.approx(limits.upper[0])


def test_partial_command_keeps_other_joints(limits):
    servo = ArmServo(limits, NEUTRAL_ARM)
    servo.set_target(['right_w2'], [1.0])
    assert servo.target.tolist() == list(NEUTRAL_ARM[:6]) + [1.0]


def test_bad_commands_raise(limits):
    servo = ArmServo(limits, NEUTRAL_ARM)
    with pytest.raises(ValueError, match='non-finite'):
        servo.set_target(['right_s0'], [np.nan])
    with pytest.raises(ValueError, match='does not have'):
        servo.set_target(['left_s0'], [0.0])
    with pytest.raises(ValueError, match='2 names and 1'):
        servo.set_target(['right_s0', 'right_s1'], [0.0])
    with pytest.raises(ValueError, match='time_constant_s'):
        ArmServo(limits, NEUTRAL_ARM, time_constant_s=0)


def test_hold_stops_motion(limits):
    servo = ArmServo(limits, NEUTRAL_ARM)
    servo.set_target(['right_s0'], [1.5])
    servo.step(0.1)
    servo.hold()
    q = servo.q.copy()
    servo.step(0.1)
    np.testing.assert_array_equal(servo.q, q)


@pytest.mark.parametrize('names,positions,words', [
    ([], [], 'names no joints'),
    (['right_s0', 'right_s0'], [0.1, 0.2], 'names a joint twice'),
    (['right_s0'], [float('nan')], 'non-finite'),
    (['right_s0', 'right_s1'], [0.1], '2 names and 1 positions'),
    (['left_s0'], [0.1], 'does not have'),
])
def test_malformed_commands_are_refused(names, positions, words):
    limits = BaxterKinematics().arm_limits('right')
    servo = ArmServo(limits, NEUTRAL_ARM)
    before = servo.target.copy()
    with pytest.raises(ValueError, match=words):
        servo.set_target(names, positions)
    assert np.array_equal(servo.target, before)


@pytest.mark.parametrize('duration', [0.0, 0.15])
def test_a_push_with_a_duration_is_a_smooth_ramp_of_the_whole_push(limits, duration):
    """SimulatedArm's push: with push_duration_s the arm moves by push_rad along a raised
    cosine over that long (no step larger than the ramp's steepest, the whole push by its
    end, nothing before it); without one it jumps in one step, as before."""
    from klwind_ros.core.robot.arm import Disturbance, SimulatedArm
    push = np.array([0.15, 0.0, 0.0, -0.10, 0.0, 0.0, 0.0])
    arm = SimulatedArm(limits, NEUTRAL_ARM, command_timeout_s=10.0, disturbance=Disturbance(
        push_at_s=0.5, push_rad=tuple(push), push_duration_s=duration))
    arm.command(0.0, RIGHT_ARM, NEUTRAL_ARM)
    dt, q = 0.001, []
    for k in range(1000):
        arm.advance(k * dt)
        q.append(arm.q.copy())
    q = np.array(q) - NEUTRAL_ARM
    steps = np.abs(np.diff(q[:, 0]))
    assert np.allclose(q[:499], 0.0)                               # nothing before 0.5 s
    if duration == 0:
        assert steps.max() > 0.14                                  # one jump
    else:
        ramp_max = 0.15 * np.pi / 2 / duration * dt                # the cosine's steepest step
        assert steps.max() <= ramp_max * 1.05 and steps.max() > 0.8 * ramp_max
        # all of the push is there by its end; nothing pulls it back before the next command
        np.testing.assert_allclose(q[int((0.5 + duration) / dt) + 1], push, atol=1e-9)
    # without a new command the arm stays pushed (the servo's target moved with it)
    np.testing.assert_allclose(q[-1], push, atol=1e-9)
