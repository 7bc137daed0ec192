"""Bags written and read back by two independent readers; recovery; refusal to overwrite."""
import numpy as np
import pytest
import yaml

from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, RIGHT_ARM
from klwind_ros.data import bagio

from conftest import make_source_bag
from mcap_check import read_joint_states_mcap


def test_write_then_read_with_rosbags_and_mcap(tmp_path):
    position = make_source_bag(tmp_path / 'a', n=500)
    series = bagio.read_joint_states(tmp_path / 'a', RIGHT_ARM)
    idx = [BAXTER_JOINT_STATE_NAMES.index(n) for n in RIGHT_ARM]
    np.testing.assert_array_equal(series.position, position[:, idx])
    assert np.all(np.diff(series.log_time_ns) == 1_000_000)
    msgs = read_joint_states_mcap(tmp_path / 'a')
    assert [m[0] for m in msgs] == [list(BAXTER_JOINT_STATE_NAMES)] * 500
    np.testing.assert_array_equal(np.array([m[1] for m in msgs]), position)
    meta = yaml.safe_load((tmp_path / 'a' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 500


def test_split_gripper_messages_are_skipped_not_mixed(tmp_path):
    path = tmp_path / 'g'
    with bagio.BagWriter(path) as bag:
        bag.add_topic(bagio.JOINT_STATES_TOPIC, bagio.JOINT_STATE_TYPE)
        for i in range(10):
            bag.write(bagio.JOINT_STATES_TOPIC, 1000 + 2 * i, bagio.joint_state_message(
                BAXTER_JOINT_STATE_NAMES, np.full(17, float(i))))
            bag.write(bagio.JOINT_STATES_TOPIC, 1001 + 2 * i, bagio.joint_state_message(
                ['r_gripper_l_finger_joint'], [0.02]))
    series = bagio.read_joint_states(path, RIGHT_ARM)
    assert series.position[:, 0].tolist() == [float(i) for i in range(10)]
    assert series.skipped == 10 and series.velocity is None


def test_recover_keeps_every_complete_chunk(tmp_path):
    position = make_source_bag(tmp_path / 'src', n=4000)
    data = (tmp_path / 'src' / 'src.mcap').read_bytes()
    killed = tmp_path / 'killed'
    killed.mkdir()
    (killed / 'killed.mcap').write_bytes(data[:int(len(data) * 0.8)])
    with pytest.raises(bagio.BagError, match='bag_tool recover'):
        bagio.read_joint_states(killed, RIGHT_ARM)
    report = bagio.recover(killed)
    assert report.truncated
    n = report.counts[bagio.JOINT_STATES_TOPIC]
    assert 1000 < n < 4000
    msgs = read_joint_states_mcap(report.output)
    np.testing.assert_array_equal(np.array([m[1] for m in msgs]), position[:n])
    assert (killed / 'killed.mcap').read_bytes() == data[:int(len(data) * 0.8)]
    with pytest.raises(bagio.BagError, match='exists already'):
        bagio.recover(killed)


def test_recover_of_a_complete_bag_keeps_everything(tmp_path):
    make_source_bag(tmp_path / 'src', n=300)
    report = bagio.recover(tmp_path / 'src', tmp_path / 'copy')
    assert not report.truncated and report.counts == {bagio.JOINT_STATES_TOPIC: 300}


def test_never_overwrites(tmp_path):
    make_source_bag(tmp_path / 'a', n=10)
    before = (tmp_path / 'a' / 'a.mcap').read_bytes()
    with pytest.raises(bagio.BagError, match='exists already'):
        make_source_bag(tmp_path / 'a', n=20)
    with pytest.raises(bagio.BagError, match='exists already'):
        bagio.BagWriter(tmp_path / 'a')
    assert (tmp_path / 'a' / 'a.mcap').read_bytes() == before


def test_bad_bags_give_errors_naming_the_file(tmp_path):
    with pytest.raises(bagio.BagError, match='no such bag'):
        bagio.read_joint_states(tmp_path / 'missing', RIGHT_ARM)
    (tmp_path / 'notes.txt').write_text('hello')
    with pytest.raises(bagio.BagError, match='notes.txt: not a bag'):
        bagio.read_joint_states(tmp_path / 'notes.txt', RIGHT_ARM)
    (tmp_path / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(bagio.BagError, match='junk.mcap'):
        bagio.read_joint_states(tmp_path / 'junk.mcap', RIGHT_ARM)
    with bagio.BagWriter(tmp_path / 'other') as bag:
        bag.add_topic('/chatter', 'std_msgs/msg/String')
        bag.write('/chatter', 1, bagio.typestore().types['std_msgs/msg/String'](data='hi'))
    with pytest.raises(bagio.BagError, match='other: no /robot/joint_states'):
        bagio.read_joint_states(tmp_path / 'other', RIGHT_ARM)


def test_stamp_order_writer_orders_and_flushes_by_stamp_time():
    from klwind_ros.data.stamp_order import StampOrderWriter

    class Bag:
        def __init__(self):
            self.log = []

        def write_raw(self, topic, t, data):
            self.log.append(('w', topic, t))

        def flush(self):
            self.log.append(('flush',))

    bag, writer = Bag(), StampOrderWriter(reorder_window_ns=50, flush_period_ns=100)
    for t, order, topic in ((30, 0, 'a'), (10, 1, 'b'), (10, 0, 'a'), (120, 0, 'a'),
                            (90, 1, 'b')):
        writer.add(t, order, topic, b'')
    assert writer.write_ready(bag) == 3                       # 10, 10, 30: older than 120-50
    assert bag.log == [('w', 'a', 10), ('w', 'b', 10), ('w', 'a', 30)]
    writer.write_ready(bag, everything=True)
    assert bag.log[3:] == [('w', 'b', 90), ('flush',), ('w', 'a', 120)]   # chunk at 100
    assert len(writer) == 0
