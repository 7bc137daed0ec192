"""preflight against the mock: it passes where the planner can run, and each fault it is for
makes its own row fail and the exit status 1 (issue 37, item 3)."""
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from klwind_ros.core.band.scene import load_scene
from klwind_ros.files import config_path, load_poses
from klwind_ros.data.preflight import Heard, Verdict, Wanted, run_checks

from conftest import ros_args

POSES = load_poses()


def preflight(params: dict, cwd, timeout: float = 90.0):
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.preflight']
                            + ros_args({'listen_s': 2.0, **params}),
                            capture_output=True, text=True, timeout=timeout, cwd=cwd)
    rows = {}
    for line in result.stdout.splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) == 4 and cells[3] in ('pass', 'FAIL', 'skipped'):
            rows[cells[0]] = cells[3]
    return result, rows


def started(node, text='mock_baxter'):
    assert node.wait_for_output('servo' if text == 'mock_baxter' else text, 30), node.output


def test_the_mock_at_its_start_passes_every_check(nodes, small_model, tmp_path):
    mock = nodes('mock_baxter', {})
    started(mock)
    result, rows = preflight({'model': str(small_model)}, tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert len(rows) == 10 and set(rows.values()) == {'pass'}, result.stdout
    assert 'preflight: 0 of 10 checks failed' in result.stdout


def test_arms_away_from_their_poses_a_wrong_interface_and_another_scene_fail(
        nodes, small_model, tmp_path):
    """Joint states at 20 Hz, the right arm 0.3 rad off the start on s0, the left 0.1 rad off
    left_hold on w1, the planner configured for ros2_control's Float64MultiArray (nobody
    subscribes that topic here), and a scene whose object is 2 cm longer than the model's:
    those five rows fail, the rest pass."""
    right = list(np.array(POSES['start_right']) + [0.3, 0, 0, 0, 0, 0, 0])
    left = list(np.array(POSES['left_hold']) + [0, 0, 0, 0, 0, 0.1, 0])
    mock = nodes('mock_baxter', {'initial_right': right, 'initial_left': left,
                                 'publish_rate_hz': 20.0})
    started(mock)
    scene = tmp_path / 'scene.yaml'
    text = config_path('scene.yaml').read_text()
    assert 'rod_length_m: 0.16 ' in text
    scene.write_text(text.replace('rod_length_m: 0.16 ', 'rod_length_m: 0.18 '))
    result, rows = preflight({'model': str(small_model), 'scene_file': str(scene),
                              'command_interface': 'float64_array'}, tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    failed = {k for k, v in rows.items() if v == 'FAIL'}
    assert failed == {'joint states: rate', 'right arm near the start', 'left arm at left_hold',
                      'command topic: subscriber and QoS',
                      "model's scene against the scene file"}, result.stdout
    assert 'differ in rod_length_m' in result.stdout
    assert '0.300 rad' in result.stdout and '0.100 rad' in result.stdout


def test_no_band_fails_the_band_rows_unless_told_there_is_no_sensor(
        nodes, small_model, tmp_path):
    mock = nodes('mock_baxter', {'world': 'none'})
    started(mock)
    # it waits for the band up to wait_s (in all) before it says there is none
    result, rows = preflight({'model': str(small_model), 'wait_s': 6.0}, tmp_path)
    assert result.returncode == 1
    assert {k for k, v in rows.items() if v == 'FAIL'} == {
        'band: rate', 'band: stamps against the joint states', 'band: frame'}, result.stdout
    result, rows = preflight({'model': str(small_model), 'band': False}, tmp_path)
    assert result.returncode == 0, result.stdout
    assert rows['band: rate'] == 'skipped'


def test_band_polygons_on_another_clock_and_frame_fail(nodes, small_model, tmp_path,
                                                       rclpy_context):
    """A band sensor whose stamps run 10 s behind the joint states (its own clock) and that
    publishes in its camera frame: the stamp and frame rows fail, the rate passes."""
    import rclpy
    from geometry_msgs.msg import Point32, PolygonStamped
    mock = nodes('mock_baxter', {'world': 'none'})
    started(mock)
    node = rclpy.create_node('fake_band_sensor')
    pub = node.create_publisher(PolygonStamped, '/klwind/band', 10)
    stop = threading.Event()

    def publish():
        while not stop.is_set():
            msg = PolygonStamped()
            t = node.get_clock().now().nanoseconds - 10_000_000_000
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
            msg.header.frame_id = 'camera'
            msg.polygon.points = [Point32(x=0.1 * k, y=0.0, z=0.0) for k in range(4)]
            pub.publish(msg)
            time.sleep(0.02)
    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    try:
        result, rows = preflight({'model': str(small_model)}, tmp_path)
    finally:
        stop.set()
        thread.join()
        node.destroy_node()
    assert result.returncode == 1
    assert rows['band: rate'] == 'pass', result.stdout
    assert rows['band: stamps against the joint states'] == 'FAIL'
    assert rows['band: frame'] == 'FAIL' and 'camera' in result.stdout


def test_without_a_robot_it_fails_after_waiting(small_model, tmp_path):
    """Also: config/preflight.yaml is a parameter file the node takes (exit 1, not 2)."""
    result = subprocess.run(
        [sys.executable, '-m', 'klwind_ros.preflight', '--ros-args', '--params-file',
         str(config_path('preflight.yaml')), '-p', f'model:={small_model}', '-p',
         'wait_s:=1.0'], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    result, rows = preflight({'model': str(small_model), 'wait_s': 1.0}, tmp_path)
    assert result.returncode == 1
    for row in ('joint states: rate', 'joint states: names', 'joint states: publishers and QoS',
                'command topic: subscriber and QoS', 'right arm near the start'):
        assert rows[row] == 'FAIL', result.stdout


def test_a_bad_parameter_is_one_line_and_exit_2(tmp_path):
    result, _ = preflight({'model': str(tmp_path / 'none.npz')}, tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().startswith('error: parameter model:')
    result, _ = preflight({'command_interface': 'torque', 'model': 'x'}, tmp_path)
    assert result.returncode == 2 and 'command_interface' in result.stderr


def _wanted(**kw):
    scene = load_scene(config_path('scene.yaml'))
    return Wanted('sensor_msgs/msg/JointState', np.zeros((1, 7)), np.zeros(7),
                  scene.to_dict(), scene, **kw)


@pytest.mark.parametrize('subscribers, ok', [
    ([('robot', 'sensor_msgs/msg/JointState', 'reliable', 'volatile')], True),
    ([('robot', 'sensor_msgs/msg/JointState', 'best_effort', 'volatile')], True),
    # a transient-local subscriber does not match the planner's volatile publisher
    ([('robot', 'sensor_msgs/msg/JointState', 'reliable', 'transient_local')], False),
    ([('robot', 'baxter_core_msgs/msg/JointCommand', 'reliable', 'volatile')], False),
    ([], False)])
def test_the_command_row_wants_a_subscriber_that_hears_the_planner(subscribers, ok):
    heard = Heard(command_subscribers=subscribers)
    row, = [r for r in run_checks(heard, _wanted()) if r.name.startswith('command topic')]
    assert (row.verdict is Verdict.PASS) == ok


def test_two_joint_state_publishers_fail():
    """Two publishers on the joint-state topic (the mock beside the real robot, or two
    bridges) interleave two arms' poses: the planner must not run on that."""
    heard = Heard(joint_publishers=[('robot', 'reliable', 'volatile'),
                                    ('mock_baxter', 'reliable', 'volatile')])
    row, = [r for r in run_checks(heard, _wanted()) if 'publishers' in r.name]
    assert row.verdict is Verdict.FAIL


def test_band_stamps_are_judged_on_what_had_been_heard():
    """ROS-free: a polygon heard before any joint state is not judged (discovery matched the
    band first); a band clock 3 s ahead fails though every stamp has a joint state 3 s later
    (only the joint states heard by a polygon's arrival count); a missed joint state moves
    one polygon a period off, and 90% of them within 5 ms still pass."""
    from klwind_ros.data.preflight import Heard, _stamp_offsets_ns
    t = [k * 50_000_000 for k in range(100)]                      # 20 Hz, ns
    heard = Heard(joint_receive_ns=t[5:], joint_stamp_ns=t[5:],          # heard from 250 ms
                  band_receive_ns=t, band_stamp_ns=t)
    offsets, unjudged = _stamp_offsets_ns(heard)
    # the first three came more than the slack (100 ms) before any joint state; the next two
    # pair with the first joint state heard, 100 and 50 ms off; the rest exactly
    assert unjudged == 3 and list(offsets[:2]) == [100_000_000, 50_000_000]
    assert len(offsets) == 97 and offsets[2:].max() == 0
    ahead = Heard(joint_receive_ns=t, joint_stamp_ns=t, band_receive_ns=t,
                  band_stamp_ns=[s + 3_000_000_000 for s in t])
    offsets, _ = _stamp_offsets_ns(ahead)
    assert (offsets > 2_800_000_000).mean() > 0.9
    dropped = Heard(joint_receive_ns=t[:50] + t[51:], joint_stamp_ns=t[:50] + t[51:],
                    band_receive_ns=t, band_stamp_ns=t)
    offsets, _ = _stamp_offsets_ns(dropped)
    assert (offsets <= 5_000_000).mean() == 0.99 and offsets.max() == 50_000_000
