"""Forward kinematics and limits against the URDF itself."""
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from klwind_ros.core.robot.joints import LEFT_ARM, NEUTRAL_ARM, RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics, default_urdf_path

# Roll joints (axes along the limb) change sign under the left/right mirror; pitch joints do not.
MIRROR = np.array([-1, 1, -1, 1, -1, 1, -1])


@pytest.fixture(scope='module')
def kin():
    return BaxterKinematics()


def test_mirrored_joint_angles_give_mirrored_gripper_positions(kin):
    rng = np.random.default_rng(1)
    lim = kin.arm_limits('right')
    for _ in range(50):
        q = rng.uniform(np.maximum(lim.lower, -lim.upper), np.minimum(lim.upper, -lim.lower))
        q[[1, 3, 5]] = rng.uniform(lim.lower, lim.upper)[[1, 3, 5]]
        right, left = kin.gripper_poses(q, MIRROR * q)
        np.testing.assert_allclose(left[:3, 3], right[:3, 3] * [1, -1, 1], atol=1e-9)


def test_mirrored_pose_is_not_a_trivial_identity(kin):
    # the same (unmirrored) angles on both arms must not give mirrored positions in general
    q = np.array([0.4, -0.3, 0.7, 1.1, 0.5, 0.6, 0.2])
    right, left = kin.gripper_poses(q, q)
    assert np.linalg.norm(left[:3, 3] - right[:3, 3] * [1, -1, 1]) > 0.05


def test_limits_table_equals_the_urdf(kin):
    root = ET.parse(default_urdf_path()).getroot()
    urdf = {j.get('name'): j.find('limit') for j in root.iter('joint')}
    for side, names in (('right', RIGHT_ARM), ('left', LEFT_ARM)):
        lim = kin.arm_limits(side)
        assert lim.names == names
        for i, name in enumerate(names):
            assert lim.lower[i] == float(urdf[name].get('lower'))
            assert lim.upper[i] == float(urdf[name].get('upper'))
            assert lim.velocity[i] == float(urdf[name].get('velocity'))


def test_limits_match_the_design_notes(kin):
    lim = kin.arm_limits('right')
    np.testing.assert_allclose(lim.lower, [-1.7017, -2.147, -3.0542, -0.05, -3.059, -1.5708,
                                           -3.059], atol=1e-4)
    np.testing.assert_allclose(lim.velocity, [1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])


def test_neutral_pose_hand_distance_is_symmetric(kin):
    right, left = kin.gripper_poses(NEUTRAL_ARM, NEUTRAL_ARM)
    assert right[1, 3] < 0 < left[1, 3]
    assert kin.hand_distance(NEUTRAL_ARM, NEUTRAL_ARM) == pytest.approx(2 * left[1, 3])


def test_named_frames_and_bad_input(kin):
    (hand,) = kin.frame_poses(['right_wrist'], right=NEUTRAL_ARM)
    assert hand.shape == (4, 4)
    with pytest.raises(KeyError, match='no frame'):
        kin.frame_poses(['no_such_frame'])
    with pytest.raises(ValueError, match='7 finite'):
        kin.gripper_poses([0.0] * 6, NEUTRAL_ARM)
    with pytest.raises(ValueError, match='7 finite'):
        kin.gripper_poses([np.nan] * 7, NEUTRAL_ARM)


def test_full_pose_ik_reaches_a_turned_pose_and_reports_what_it_cannot(kin):
    """solve_pose turns the gripper about an axis other than its own (here 30 deg about the
    vertical, which the direction-only IK leaves to the free roll) to 1e-6, and a pose out of
    reach comes back with its error, not as success."""
    import pinocchio as pin

    from klwind_ros.core.robot.ik import ArmIK
    from klwind_ros.files import load_poses
    q0 = np.array(load_poses()['start_right'])
    pose = kin.frame_poses(('right_gripper',), right=q0, left=np.zeros(7))[0]
    target = pin.exp3(np.array([0.0, 0.0, np.radians(30.0)])) @ pose[:3, :3]
    ik = ArmIK(kin, 'right', q0)
    result = ik.solve_pose(q0, pose[:3, 3] + [0.0, 0.0, 0.02], target, iterations=100)
    assert result.position_error_m < 1e-6 and result.direction_error_rad < 1e-6
    reached = kin.frame_poses(('right_gripper',), right=result.q, left=np.zeros(7))[0]
    assert np.allclose(reached[:3, :3], target, atol=1e-5)
    assert np.all(kin.arm_limits('right').contains(result.q[None])[0])
    far = ik.solve_pose(q0, pose[:3, 3] + [2.0, 0.0, 0.0], target, iterations=50)
    assert far.position_error_m > 0.5
