"""Joint-state samples to arm vectors, by name."""
import numpy as np
import pytest

from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, RIGHT_ARM, JointStateMerger


def test_real_robot_names_are_alphabetical_and_seventeen():
    assert len(BAXTER_JOINT_STATE_NAMES) == 17
    assert list(BAXTER_JOINT_STATE_NAMES) == sorted(BAXTER_JOINT_STATE_NAMES)
    assert BAXTER_JOINT_STATE_NAMES[0] == 'head_nod'


def test_merger_merges_split_messages():
    m = JointStateMerger()
    arm = list(BAXTER_JOINT_STATE_NAMES)
    m.update(arm, np.arange(17.0), np.ones(17))
    m.update(['r_gripper_l_finger_joint'], [0.01])
    assert m.has(RIGHT_ARM + ('r_gripper_l_finger_joint',))
    assert m.positions(['r_gripper_l_finger_joint']).tolist() == [0.01]
    assert m.positions(RIGHT_ARM).tolist() == [float(arm.index(n)) for n in RIGHT_ARM]
    assert m.velocities(RIGHT_ARM).tolist() == [1.0] * 7
    assert m.velocities(['r_gripper_l_finger_joint']) is None
    with pytest.raises(KeyError, match='left_gripper'):
        m.positions(['left_gripper'])
    with pytest.raises(ValueError, match='2 names but 1'):
        m.update(['a', 'b'], [1.0])
