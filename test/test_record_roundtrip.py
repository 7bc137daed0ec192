"""Mock replay -> recorder over real DDS, in separate processes, read back by two readers."""
import signal
import subprocess

import numpy as np
import pytest

from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, RIGHT_ARM
from klwind_ros.data import bagio

from conftest import make_source_bag
from mcap_check import read_joint_states_mcap


def _record(nodes, tmp_path, source, name, rate_factor=1.0, extra=None, mock_extra=None):
    recorder = nodes('recorder', {'output_dir': str(tmp_path / 'out'), 'bag_name': name,
                                  'status_period_s': 0.5, **(extra or {})})
    assert recorder.wait_for_output('recording')
    mock = nodes('mock_baxter', {'mode': 'replay', 'bag': str(source), 'rate_factor': rate_factor,
                                 'wait_for_subscribers': 1, 'exit_when_done': True,
                                 **(mock_extra or {})})
    assert mock.wait(60) == 0, mock.output
    return recorder, mock


def test_replay_at_1khz_is_recorded_without_loss(nodes, tmp_path):
    n = 2000
    position = make_source_bag(tmp_path / 'src', n=n, rate_hz=1000.0)
    recorder, mock = _record(nodes, tmp_path, tmp_path / 'src', 'rec')
    assert f'replay finished: {n} messages' in mock.output
    recorder.signal(signal.SIGINT)
    assert recorder.wait(20) == 0, recorder.output
    bag = tmp_path / 'out' / 'rec'
    assert 'closed' in recorder.output

    series = bagio.read_joint_states(bag, RIGHT_ARM)          # rosbags
    idx = [BAXTER_JOINT_STATE_NAMES.index(j) for j in RIGHT_ARM]
    assert len(series.position) == n
    np.testing.assert_array_equal(series.position, position[:, idx])
    msgs = read_joint_states_mcap(bag)                        # mcap + mcap-ros2-support
    assert len(msgs) == n
    assert all(names == list(BAXTER_JOINT_STATE_NAMES) for names, _ in msgs)
    np.testing.assert_array_equal(np.array([p for _, p in msgs]), position)
    # the recorded timing is the published one: 1 kHz over about 2 s
    span_s = (series.log_time_ns[-1] - series.log_time_ns[0]) * 1e-9
    assert 1.8 < span_s < 3.0


def test_receive_mode_logs_the_receive_time_not_the_old_stamps(nodes, tmp_path):
    """A replay that keeps the bag's own (years old) header stamps, recorded with the
    default ``log_time: receive``: the log times are when the messages came, the stamps are
    kept as they were."""
    import time
    n = 200
    make_source_bag(tmp_path / 'src', n=n, rate_hz=200.0)
    t0 = time.time_ns()
    recorder, mock = _record(nodes, tmp_path, tmp_path / 'src', 'rec',
                             extra={'log_time': 'receive'}, mock_extra={'restamp': False})
    recorder.signal(signal.SIGINT)
    assert recorder.wait(20) == 0, recorder.output
    t1 = time.time_ns()
    source = bagio.read_joint_states(tmp_path / 'src', RIGHT_ARM)
    series = bagio.read_joint_states(tmp_path / 'out' / 'rec', RIGHT_ARM)
    assert len(series.position) == n
    np.testing.assert_array_equal(series.stamp_ns, source.stamp_ns)
    assert series.stamp_ns[0] < t0 - 10**16                 # stamps from 2023
    assert np.all((series.log_time_ns >= t0) & (series.log_time_ns <= t1))


def test_extra_topics_and_restart_make_a_second_bag(nodes, tmp_path, rclpy_context):
    """Extra topics are discovered by type; stop + start by service opens a new bag."""
    import rclpy
    from geometry_msgs.msg import Point32, PolygonStamped
    from std_srvs.srv import Trigger

    node = rclpy.create_node('roundtrip_helper')
    try:
        pub = node.create_publisher(PolygonStamped, '/klwind/band', 10)
        recorder = nodes('recorder', {'output_dir': str(tmp_path / 'out'), 'bag_name': 'b',
                                      'topics': ['/klwind/band']})
        assert recorder.wait_for_output('recording')
        assert recorder.wait_for_output('subscribed to /klwind/band', 20)
        for _ in range(100):
            if pub.get_subscription_count():
                break
            rclpy.spin_once(node, timeout_sec=0.05)
        for i in range(5):
            msg = PolygonStamped()
            msg.polygon.points = [Point32(x=float(i), y=0.0, z=0.0)]
            pub.publish(msg)
        pub.wait_for_all_acked()
        for service, expect in (('/recorder/stop', 'stopped'), ('/recorder/start', 'b_2')):
            client = node.create_client(Trigger, service)
            assert client.wait_for_service(timeout_sec=10)
            future = client.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, future, timeout_sec=10)
            assert future.result().success and expect in future.result().message
    finally:
        node.destroy_node()
    recorder.signal(signal.SIGINT)
    assert recorder.wait(20) == 0
    points = [m.msg.polygon.points[0].x for m in bagio.iter_messages(tmp_path / 'out' / 'b')]
    assert points == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert bagio.summarize(tmp_path / 'out' / 'b_2')['messages'] == 0


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_interrupt_leaves_a_complete_valid_bag(nodes, tmp_path, sig):
    make_source_bag(tmp_path / 'src', n=3000, rate_hz=1000.0)
    recorder = nodes('recorder', {'output_dir': str(tmp_path / 'out'), 'bag_name': 'int'})
    assert recorder.wait_for_output('recording')
    mock = nodes('mock_baxter', {'mode': 'replay', 'bag': str(tmp_path / 'src'),
                                 'wait_for_subscribers': 1})
    assert mock.wait_for_output('replay started', 60)
    assert recorder.wait_for_output('subscribed')
    import time
    time.sleep(1.5)                     # the experiment: interrupted mid-replay (3 s long)
    recorder.signal(sig)
    assert recorder.wait(20) == 0, recorder.output
    bag = tmp_path / 'out' / 'int'
    assert (bag / 'metadata.yaml').exists()
    n = bagio.summarize(bag)['messages']
    assert 200 < n < 3000
    assert len(read_joint_states_mcap(bag)) == n


def test_sigkill_loses_at_most_the_last_flush(nodes, tmp_path):
    import time
    position = make_source_bag(tmp_path / 'src', n=4000, rate_hz=1000.0)
    recorder = nodes('recorder', {'output_dir': str(tmp_path / 'out'), 'bag_name': 'k',
                                  'flush_period_s': 0.25})
    assert recorder.wait_for_output('recording')
    mock = nodes('mock_baxter', {'mode': 'replay', 'bag': str(tmp_path / 'src'),
                                 'wait_for_subscribers': 1})
    assert mock.wait_for_output('replay started', 60)       # matched: publishing at 1 kHz
    time.sleep(1.5)                                          # the experiment: 1.5 s of data
    recorder.signal(signal.SIGKILL)
    recorder.wait(10)
    bag = tmp_path / 'out' / 'k'
    assert not (bag / 'metadata.yaml').exists()
    report = bagio.recover(bag)
    n = report.counts[bagio.JOINT_STATES_TOPIC]
    # killed 1.5 s into the replay at 1 kHz, with a flush every 0.25 s: at most the last
    # 0.25 s (250 messages) may be lost
    assert n >= 1500 - 250, report
    msgs = read_joint_states_mcap(report.output)
    np.testing.assert_array_equal(np.array([p for _, p in msgs]), position[:n])


def test_recorder_never_overwrites_a_bag(tmp_path):
    from conftest import run_node
    make_source_bag(tmp_path / 'out' / 'taken', n=10)
    before = sorted(p.read_bytes() for p in (tmp_path / 'out' / 'taken').iterdir())
    result = run_node('recorder', {'output_dir': str(tmp_path / 'out'), 'bag_name': 'taken'},
                      tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f'error: parameter bag_name: {tmp_path / "out" / "taken"} exists already, '
        'not overwriting it']
    assert sorted(p.read_bytes() for p in (tmp_path / 'out' / 'taken').iterdir()) == before


def test_messages_queued_at_sigint_are_still_written(nodes, tmp_path, rclpy_context):
    """With a 5 s poll period, everything published lies queued when SIGINT comes."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    recorder = nodes('recorder', {'output_dir': str(tmp_path / 'out'), 'bag_name': 'q',
                                  'poll_period_s': 5.0, 'flush_period_s': 10.0})
    node = rclpy.create_node('queued_publisher')
    try:
        pub = node.create_publisher(JointState, '/robot/joint_states',
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        assert recorder.wait_for_output('subscribed', 20)
        while pub.get_subscription_count() == 0:
            rclpy.spin_once(node, timeout_sec=0.05)
        import time
        time.sleep(0.1)                  # well inside the first 5 s poll period
        for i in range(200):
            pub.publish(JointState(name=['right_s0'], position=[float(i)]))
        assert pub.wait_for_all_acked()
        recorder.signal(signal.SIGINT)
        assert recorder.wait(20) == 0
    finally:
        node.destroy_node()
    values = [m.msg.position[0] for m in bagio.iter_messages(tmp_path / 'out' / 'q')]
    assert values == [float(i) for i in range(200)]


def test_a_full_disk_ends_the_recording_with_one_line(nodes, tmp_path):
    """The recorder writes to a 256 kB file system: it stops with one error line naming the
    bag and exit status 1, and what reached the disk is recoverable."""
    small = tmp_path / 'small'
    small.mkdir()
    mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs', str(small)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f'cannot mount a small tmpfs here ({mounted.stderr.strip()}): needs root')
    try:
        make_source_bag(tmp_path / 'src', n=20000, rate_hz=1000.0)
        recorder = nodes('recorder', {'output_dir': str(small), 'bag_name': 'full',
                                      'flush_period_s': 0.1})
        assert recorder.wait_for_output('recording')
        nodes('mock_baxter', {'mode': 'replay', 'bag': str(tmp_path / 'src'),
                              'wait_for_subscribers': 1})
        assert recorder.wait(60) == 1, recorder.output
        errors = [line for line in recorder.output.splitlines() if '[ERROR]' in line]
        assert len(errors) == 1 and 'cannot write' in errors[0] and 'bag_tool recover' in \
            errors[0], recorder.output
        report = bagio.recover(small / 'full', tmp_path / 'saved')
        assert report.counts[bagio.JOINT_STATES_TOPIC] > 100
    finally:
        subprocess.run(['umount', str(small)], capture_output=True)


def test_a_timed_recording_counts_from_its_first_message(nodes, tmp_path):
    """``duration_s`` started before any publisher (the robot still coming up, or discovery
    slow on a loaded host): the recorder waits for the first message, then records that long,
    and exits 0 by itself. It once counted from the bag's opening and closed an empty bag
    when discovery took longer than the duration (the guide's rehearsal met that in CI)."""
    import time
    recorder = nodes('recorder', {'output_dir': str(tmp_path / 'out'), 'bag_name': 'timed',
                                  'duration_s': 1.0})
    assert recorder.wait_for_output('recording')
    time.sleep(2.0)                               # longer than the duration, nothing heard
    assert recorder.proc.poll() is None, recorder.output
    mock = nodes('mock_baxter', {})               # servo mode: joint states at 100 Hz
    assert recorder.wait(60) == 0, recorder.output + mock.output
    n = len(read_joint_states_mcap(tmp_path / 'out' / 'timed'))
    assert 50 <= n <= 250, n                      # about 1 s of 100 Hz
