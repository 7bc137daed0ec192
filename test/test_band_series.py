"""read_band_series: band polygons paired with the joint state of the nearest stamp."""
import numpy as np
import pytest

from klwind_ros.core.band.scene import load_scene
from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, LEFT_ARM, RIGHT_ARM
from klwind_ros.data import bagio
from klwind_ros.data.band_series import nearest_rows, read_band_series
from klwind_ros.files import load_poses

from conftest import REPO

START_RIGHT, LEFT_HOLD = load_poses()['start_right'], load_poses()['left_hold']


def test_unpaired_polygon_is_an_error_or_skipped(tmp_path):
    """A polygon whose joint state is not in the bag (a live recording that subscribed to
    the joint states a moment late) raises by default, and is left out with skip_unpaired."""
    geom = load_scene(REPO / 'config' / 'scene.yaml')
    index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
    position = np.zeros(len(BAXTER_JOINT_STATE_NAMES))
    position[[index[n] for n in RIGHT_ARM]] = START_RIGHT
    position[[index[n] for n in LEFT_ARM]] = LEFT_HOLD
    band = np.array([[0.6, -0.1, -0.2], [0.6, -0.2, -0.1], [0.7, -0.15, -0.15]])
    t0 = 1_800_000_000_000_000_000
    path = tmp_path / 'bag'
    with bagio.BagWriter(path) as bag:
        bag.add_topic(bagio.JOINT_STATES_TOPIC, bagio.JOINT_STATE_TYPE)
        bag.add_topic(bagio.BAND_TOPIC, 'geometry_msgs/msg/PolygonStamped')
        bag.write_raw(bagio.BAND_TOPIC, t0, bagio.polygon_stamped_cdr(band, t0, 'base'))
        for k in range(1, 4):
            t = t0 + k * 10_000_000
            bag.write(bagio.JOINT_STATES_TOPIC, t, bagio.joint_state_message(
                BAXTER_JOINT_STATE_NAMES, position, np.zeros_like(position),
                np.zeros_like(position), stamp_ns=t))
            bag.write_raw(bagio.BAND_TOPIC, t, bagio.polygon_stamped_cdr(band, t, 'base'))
    with pytest.raises(bagio.BagError, match='has no joint state within 5 ms of its stamp'):
        read_band_series(path, geom)
    series = read_band_series(path, geom, skip_unpaired=True)
    assert len(series.gli) == 3 and series.unpaired == 1
    assert series.stamp_ns[0] == t0 + 10_000_000


def test_a_polygon_is_paired_with_the_joint_state_nearest_its_stamp():
    """A real sensor stamps its own time: each polygon goes with the joint state nearest it,
    within 5 ms (half a 100 Hz period), ties to the earlier; further off it has none."""
    joints = np.array([100, 110, 120, 130], dtype=np.int64) * 1_000_000
    ms = 1_000_000
    stamps = np.array([100, 103, 96, 107, 115, 124, 135, 136, 80], dtype=np.int64) * ms
    assert nearest_rows(joints, stamps).tolist() == [0, 0, 0, 1, 1, 2, 3, -1, -1]
    # joint states out of stamp order (a bag in receive order) pair the same
    shuffled = np.array([2, 0, 3, 1])
    assert nearest_rows(joints[shuffled], stamps).tolist() == \
        [1, 1, 1, 3, 3, 0, 2, -1, -1]
    assert nearest_rows(np.array([], dtype=np.int64), stamps[:2]).tolist() == [-1, -1]
