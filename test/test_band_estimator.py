"""The band estimator: wraps counted from the joints alone, checked against the physics band
it never sees (the shipped physics demonstrations' recorded band), and its node over DDS."""
from __future__ import annotations

import json
import time

import numpy as np
import pytest

from conftest import REPO
from klwind_ros.core.band.estimator import BandEstimator, CounterSettings, WrapCounter
from klwind_ros.core.band.gli import gli
from klwind_ros.core.band.physics import physics_from_dict, starting_band
from klwind_ros.core.band.scene import load_scene
from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.data import bagio
from klwind_ros.data.band_series import read_band_series
from klwind_ros.files import config_path

PHYSICS_BAGS = REPO / 'bags' / 'physics'
#: a wrap's GLI on the physics band (levels 0.85, 1.84, 2.81)
WRAP_GLI = 0.975


@pytest.fixture(scope='module')
def world():
    manifest = json.loads((PHYSICS_BAGS / 'demos.json').read_text())
    return (load_scene(config_path('scene.yaml')),
            physics_from_dict(manifest['physics'], 'demos.json'), BaxterKinematics())


def _poses(kin, q):
    return kin.frame_poses(('right_gripper', 'left_gripper'), right=q[:7], left=q[7:])


def _demo(name, world):
    geom, _, kin = world
    joints = bagio.read_joint_states(PHYSICS_BAGS / name, RIGHT_ARM + LEFT_ARM)
    truth = read_band_series(PHYSICS_BAGS / name, geom, kin, joints=joints)
    return joints, truth


@pytest.mark.parametrize('name', ['demo_00', 'demo_05'])
def test_the_count_of_a_recorded_physics_demonstration_and_its_last_gli(name, world):
    """One demonstration of each kind (once, twice): the recorded joints in, one at a time;
    the count is the recorded band's, and the placed band's GLI is the physics band's over
    the last second. A counter that took every pointing, the valve's spin or the band line's
    rotation about the object (the kinematic world's rule: 0.1 to 0.2 turns here) fails."""
    geom, physics, kin = world
    joints, truth = _demo(name, world)
    true_wraps = round((truth.gli[-1] - truth.gli[0]) / WRAP_GLI)
    assert true_wraps == (1 if name == 'demo_00' else 2)
    estimator = BandEstimator(geom, physics)
    counts, glis = [], []
    for q in joints.position:
        e = estimator.update(*_poses(kin, q))
        counts.append(e.wraps)
        glis.append(e.gli)
    assert estimator.wraps == true_wraps
    # counted once per plunge, never taken back
    assert np.all(np.diff(counts) >= 0) and sorted(set(counts)) == list(range(true_wraps + 1))
    t = (joints.stamp_ns - joints.stamp_ns[-1]) * 1e-9
    rows = np.searchsorted(truth.stamp_ns, joints.stamp_ns[t > -1.0]).clip(0, len(truth.gli) - 1)
    assert np.max(np.abs(np.array(glis)[t > -1.0] - truth.gli[rows])) < 0.05


def test_a_plunge_without_its_roll_adds_no_wrap(world):
    """The same pointing and levelling with the wrist roll held where the pointing found it:
    no wrap (a counter of pointings alone would count one)."""
    geom, physics, kin = world
    joints, _ = _demo('demo_00', world)
    counter = WrapCounter(geom, physics)
    held = None
    for q in joints.position:
        q = q.copy()
        if counter.pointing:
            held = q[6] if held is None else held
            q[6] = held
        counter.update(*_poses(kin, q))
    assert held is not None            # it pointed
    assert counter.wraps == 0 and not counter.pointing


def test_a_spin_held_level_adds_no_wrap(world):
    """The valve: the object spun a whole turn about its own axis while level."""
    geom, physics, kin = world
    joints, _ = _demo('demo_00', world)
    q = joints.position[0].copy()
    counter = WrapCounter(geom, physics)
    for roll in np.linspace(q[6], q[6] + 2 * np.pi, 200):
        q[6] = roll
        counter.update(*_poses(kin, q))
        assert not counter.pointing
    assert counter.wraps == 0


def test_reset_and_start_counts(world):
    """A start of one wrap places the world's wound1 band; reset goes back to hooked."""
    geom, physics, kin = world
    joints, _ = _demo('demo_00', world)
    right, left = _poses(kin, joints.position[0])
    e = BandEstimator(geom, physics, wraps=1, vertices=200).update(right, left)
    band, _ = starting_band(geom, physics, right, left, 1, samples=200)
    assert e.wraps == 1 and np.array_equal(e.band, band)
    assert e.gli == pytest.approx(1.84, abs=0.05)
    estimator = BandEstimator(geom, physics, wraps=2)
    estimator.reset(0)
    assert estimator.update(right, left).gli == pytest.approx(0.85, abs=0.05)


def test_bad_settings_and_poses_are_refused(world):
    geom, physics, kin = world
    for kwargs in ({'point_deg': 70.0}, {'roll_deg': float('nan')}, {'level_deg': 0},
                   {'level_deg': 200.0}):
        with pytest.raises(ValueError):
            CounterSettings(**kwargs)
    with pytest.raises(ValueError, match='wraps'):
        BandEstimator(geom, physics, wraps=-1)
    with pytest.raises(ValueError, match='vertices'):
        BandEstimator(geom, physics, vertices=3)
    pose = np.eye(4)
    pose[0, 3] = np.nan
    with pytest.raises(ValueError, match='right_pose'):
        BandEstimator(geom, physics).update(pose, np.eye(4))


def test_the_node_over_dds_counts_and_stamps_each_polygon_with_its_joint_state(
        nodes, rclpy_context, world):
    """Joint states of demo_00 in (with a gripper message and a non-finite one among them);
    each polygon stamped with a joint state that was sent and was not in a pointing (none is
    published there), frame base, its GLI the one published; the count for every joint state,
    one at the end; setting ``start`` resets it and a bad one is refused."""
    import rclpy
    from geometry_msgs.msg import PolygonStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    geom, physics, kin = world
    joints, _ = _demo('demo_00', world)
    node_proc = nodes('band_estimator', {})
    # which of the joint states sent (every second one) are in a pointing, by the core
    counter = WrapCounter(geom, physics)
    pointing = {}
    for i in range(1, len(joints.position), 2):
        counter.update(*_poses(kin, joints.position[i]))
        pointing[int(joints.stamp_ns[i])] = counter.pointing
    assert 0.3 < np.mean(list(pointing.values())) < 0.7
    assert node_proc.wait_for_output('counting from hooked', 30), node_proc.output
    node = rclpy.create_node('estimator_test')
    reliable = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    polygons, objects, glis, windings = [], [], [], []

    def on_polygon(store):
        return lambda m: store.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec,
                                       m.header.frame_id,
                                       np.array([[p.x, p.y, p.z] for p in m.polygon.points])))
    node.create_subscription(PolygonStamped, '/klwind/band', on_polygon(polygons), reliable)
    node.create_subscription(PolygonStamped, '/klwind/object', on_polygon(objects), reliable)
    node.create_subscription(Float64, '/klwind/gli', lambda m: glis.append(m.data), reliable)
    node.create_subscription(Float64, '/klwind/winding', lambda m: windings.append(m.data),
                             reliable)
    pub = node.create_publisher(JointState, '/robot/joint_states', reliable)
    sent: list[int] = []

    def send(i, names=RIGHT_ARM + LEFT_ARM, position=None):
        msg = JointState(name=list(names))
        stamp = int(joints.stamp_ns[i])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
        msg.position = [float(v) for v in (joints.position[i] if position is None
                                           else position)]
        pub.publish(msg)
        if position is None and len(names) == 14:
            sent.append(stamp)

    def spin_until(condition, timeout=30.0):
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)
        return condition()

    try:
        # discovery: the first pose until a polygon comes back (a standing pose counts nothing)
        assert spin_until(lambda: (send(0), rclpy.spin_once(node, timeout_sec=0.05),
                                   bool(polygons))[2])
        spin_until(lambda: False, timeout=0.5)      # the discovery's outputs in
        sent.clear()
        w0 = len(windings)
        send(1, names=['r_gripper_l_finger_joint'], position=[0.01])  # merged, no polygon
        send(1, position=[float('nan')] * 14)                        # dropped, said
        for i in range(1, len(joints.position), 2):
            send(i)
            # paced to the node's speed, so that its best-effort subscription drops little
            spin_until(lambda: len(windings) - w0 >= len(sent) - 5, timeout=5.0)
        assert not pointing[sent[-1]]
        assert spin_until(lambda: polygons[-1][0] == sent[-1])
        # the outputs of one joint state go out together, reliably: one of each per polygon
        assert spin_until(lambda: len(polygons) == len(objects) == len(glis))
        assert windings[-1] == 1.0 and max(windings) == 1.0
        stamps = {s for s, _, _ in polygons if s != int(joints.stamp_ns[0])}
        level = {s for s in sent if not pointing[s]}
        assert stamps <= level and len(stamps) >= 0.95 * len(level)
        assert len(windings) - w0 >= 0.95 * len(sent)
        assert {f for _, f, _ in polygons} == {'base'}
        # the GLI published is the polygon's as a consumer computes it (float32 vertices)
        for k in (len(polygons) // 3, -1):
            assert gli(polygons[k][2], objects[k][2], closed_a=True) == pytest.approx(
                glis[k], abs=1e-9)
        assert glis[-1] == pytest.approx(1.84, abs=0.06)
        assert 'non-finite' in node_proc.output

        client = node.create_client(SetParameters, '/band_estimator/set_parameters')
        assert client.wait_for_service(timeout_sec=20)

        def set_start(value):
            future = client.call_async(SetParameters.Request(parameters=[Parameter(
                name='start', value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                   string_value=value))]))
            rclpy.spin_until_future_complete(node, future, timeout_sec=20)
            return future.result().results[0]
        refused = set_start('wound3')
        assert not refused.successful and 'start' in refused.reason
        assert set_start('hooked').successful
        n, n_gli = len(windings), len(glis)
        send(len(joints.position) - 1)
        assert spin_until(lambda: len(windings) > n and len(glis) > n_gli)
        assert windings[-1] == 0.0 and glis[-1] == pytest.approx(0.85, abs=0.06)
        assert node_proc.proc.poll() is None
    finally:
        node.destroy_node()
