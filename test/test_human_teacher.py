"""The second demonstrator (teach/human.py) varies what the scripted teacher holds
fixed, measured on the motions it makes (not on the parameters it drew), and its
demonstrations still pass the scripted teacher's checks."""
import numpy as np
import pytest

from klwind_ros.core.band.scene import load_scene
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.teach import human, teacher
from klwind_ros.files import config_path

# 200 Hz instead of 1 kHz: the same motions, a fifth of the IK
SETUP = teacher.TeacherSetup(rate_hz=200.0)


@pytest.fixture(scope='module')
def made():
    geom, kin = load_scene(config_path('scene.yaml')), BaxterKinematics()
    demos = {'human': [human.generate(s, geom, SETUP, kin) for s in (200, 201, 202)],
             'scripted': [teacher.generate(s, geom, SETUP, kin) for s in (0, 1)]}
    return demos, kin


def rod_azimuth_speed(demo, kin):
    """Angular speed (rad/s) of the rod direction about the vertical, per sample."""
    z = np.array([kin.gripper_poses(q, demo.left)[0][:3, 2] for q in demo.right])
    azimuth = np.unwrap(np.arctan2(z[:, 1], z[:, 0]))
    return np.gradient(azimuth, demo.t_s)


def stirring(demo, kin):
    """The samples where the rod turns (faster than 0.5 rad/s), and that speed."""
    speed = np.abs(rod_azimuth_speed(demo, kin))
    return speed > 0.5, speed


def test_the_human_demonstrations_pass_the_checks_and_wind_twice(made):
    demos, kin = made
    for demo in demos['human']:
        assert teacher.check(demo, kin) == [], demo.seed


def test_the_human_starts_vary_where_the_scripted_ones_do_not(made):
    demos, kin = made
    wrist = {k: np.array([kin.frame_poses(['right_w1'], right=d.right[0])[0][:3, 3]
                          for d in v]) for k, v in demos.items()}
    assert np.ptp(wrist['scripted'], axis=0).max() < 5e-3        # its 2 mm sway only
    assert np.ptp(wrist['human'], axis=0).max() > 0.01           # cm, not mm


def test_the_human_stirring_speed_varies_within_a_turn(made):
    """Coefficient of variation of the rod's angular speed over the faster 70% of the
    stirring samples (the ramps in and out of a turn left out): the scripted teacher
    cruises (0.05 to 0.09, its sway), the human one speeds up and slows down."""
    demos, kin = made

    def variation(demo):
        moving, speed = stirring(demo, kin)
        s = speed[moving]
        s = s[s > np.percentile(s, 30)]
        return s.std() / s.mean()
    scripted = max(variation(d) for d in demos['scripted'])
    assert np.mean([variation(d) for d in demos['human']]) > 1.4 * scripted


def test_the_human_hand_distance_drifts_while_winding(made):
    """Spread of the hand distance while the rod turns: under 2 cm for the scripted teacher
    (its stir at one height), more for the human one, whose height drifts and steps."""
    demos, kin = made

    def spread(demo):
        moving, _ = stirring(demo, kin)
        return np.ptp(demo.hand_distance_m[moving])
    assert max(spread(d) for d in demos['human']) > max(spread(d) for d in demos['scripted'])


def test_the_same_seed_makes_the_same_human_demonstration(made):
    demos, kin = made
    again = human.generate(200, load_scene(config_path('scene.yaml')), SETUP, kin)
    assert np.array_equal(again.right, demos['human'][0].right)
