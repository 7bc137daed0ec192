"""planner over DDS: bad input, safety properties, interfaces, closed loop on the mock."""
import time

import numpy as np
import pytest

from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES, LEFT_ARM, RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.data import bagio

from conftest import DEMOS, run_node, train

SCALE = 0.5


@pytest.fixture(scope='module')
def small_models(tmp_path_factory):
    d = tmp_path_factory.mktemp('models')
    return [train(d / 'a.npz', 60, 2, seed=1, demos=DEMOS[2:6]),
            train(d / 'b.npz', 150, 3, seed=2, demos=DEMOS[4:])]


def _error(result):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith('error: '), result.stderr
    return lines[0]


def test_bad_input(small_models, tmp_path):
    (tmp_path / 'x.npz').write_bytes(b'nope')
    line = _error(run_node('planner', {'model': str(tmp_path / 'x.npz')}, tmp_path))
    assert 'parameter model' in line and 'x.npz' in line
    model = str(small_models[0])
    line = _error(run_node('planner', {'model': model, 'H_ref': 0.05}, tmp_path))
    assert "parameter H_ref: 0.05 m is outside the range the model can reach" in line
    line = _error(run_node('planner', {'model': model, 'w_ref': '.nan'}, tmp_path))
    assert 'parameter w_ref' in line
    line = _error(run_node('planner', {'model': model, 'command_interface': 'baxter'},
                           tmp_path))
    assert 'baxter_core_msgs' in line
    line = _error(run_node('planner', {'model': model, 'command_interface': 'torque'},
                           tmp_path))
    assert 'parameter command_interface' in line


class FakeRobot:
    """Publishes joint states and records the planner's commands, in this process."""

    def __init__(self, kind=None, topic='/robot/limb/right/joint_command'):
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        self.rclpy, self.JointState = rclpy, JointState
        self.node = rclpy.create_node('fake_robot')
        self.pub = self.node.create_publisher(JointState, '/robot/joint_states', 10)
        self.commands = []                        # (receive time, positions)
        self.sent = []                            # (send time, right arm)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(kind or JointState, topic, self._on_command, qos)

    def _on_command(self, msg):
        values = getattr(msg, 'position', None) or getattr(msg, 'data', None)
        if values is None and hasattr(msg, 'points'):
            values = msg.points[0].positions
        self.commands.append((time.monotonic(), np.array(values)))

    def publish(self, right, left, names=BAXTER_JOINT_STATE_NAMES):
        index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
        pos = np.zeros(17)
        pos[[index[n] for n in RIGHT_ARM]] = right
        pos[[index[n] for n in LEFT_ARM]] = left
        msg = self.JointState(name=list(names), position=[float(pos[index[n]]) for n in names],
                              velocity=[0.0] * len(names))
        self.pub.publish(msg)
        self.sent.append((time.monotonic(), np.array(right)))

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=0.002)

    def close(self):
        self.node.destroy_node()


@pytest.mark.parametrize('which,seed', [(0, 11), (1, 12)])
def test_safety_properties_with_random_models_and_joint_states(small_models, nodes, which,
                                                               seed, rclpy_context):
    limits = BaxterKinematics().arm_limits('right')
    rng = np.random.default_rng(seed)
    left = np.array(bagio.read_joint_states(DEMOS[0], LEFT_ARM).position[0])
    start = rng.uniform(limits.lower + 0.2, limits.upper - 0.2)
    robot = FakeRobot()
    planner = nodes('planner', {'model': str(small_models[which]), 'velocity_scale': SCALE,
                                'stale_timeout_s': 0.2, 'windings': 2})
    try:
        assert planner.wait_for_output('policy solved', 30)
        # both ways matched first, so that the silence below means something
        deadline = time.monotonic() + 30
        while not (robot.pub.get_subscription_count() >= 1 and robot.node.count_publishers(
                '/robot/limb/right/joint_command') >= 1) and time.monotonic() < deadline:
            robot.spin(0.05)
        assert robot.pub.get_subscription_count() >= 1, 'the planner never subscribed'
        # right-arm joints missing: nothing may be published
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            robot.publish(np.zeros(7), left, names=[n for n in BAXTER_JOINT_STATE_NAMES
                                                    if n not in RIGHT_ARM])
            robot.spin(0.01)
        assert robot.commands == []
        # the measured pose, held until the planner commands (discovery can take seconds on
        # a busy host) and 0.3 s more, then a random walk with jumps
        q = start.copy()
        deadline = time.monotonic() + 20
        while not robot.commands and time.monotonic() < deadline:
            robot.publish(q, left)
            robot.spin(0.01)
        for k in range(270):
            if k > 30:
                q = limits.clip(q + rng.normal(scale=0.05, size=7))
            robot.publish(q, left)
            robot.spin(0.01)
        stopped = time.monotonic()
        robot.spin(1.0)                       # joint states stop: commands must stop
    finally:
        robot.close()
    times = np.array([t for t, _ in robot.commands])
    cmds = np.array([c for _, c in robot.commands])
    assert len(cmds) > 100
    assert np.all(limits.contains(cmds))
    step = limits.velocity * SCALE / 100.0
    # one step a tick from the last command, or (the walk leaves the commands behind, as no
    # servo would) one step from a measured pose: the commands started again from it
    sent = np.array([limits.clip(q) for _, q in robot.sent])
    jumps = np.flatnonzero(np.any(np.abs(np.diff(cmds, axis=0)) > step + 1e-9, axis=1)) + 1
    for i in jumps:
        assert np.any(np.all(np.abs(sent - cmds[i]) <= step + 1e-9, axis=1)), i
    assert len(jumps) < len(cmds) / 2
    assert np.all(np.abs(cmds[0] - start) <= step + 1e-9)        # starts at the measured pose
    assert times[-1] <= stopped + 0.2 + 0.1                       # timeout + a tick + latency
    assert planner.wait_for_output('joint states are stale: holding', 5)


def test_non_finite_joint_states_never_become_commands(small_models, nodes, rclpy_context):
    """A stream where half the joint states carry a NaN or inf (positions or velocities) and
    some band polygons are broken: every command is finite and inside the limits; a stream of
    nothing but broken states counts as stale (no commands); the node lives on and commands
    again once the states are clean."""
    from geometry_msgs.msg import Point32, PolygonStamped
    limits = BaxterKinematics().arm_limits('right')
    rng = np.random.default_rng(5)
    left = np.array(bagio.read_joint_states(DEMOS[0], LEFT_ARM).position[0])
    q = np.array(bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0])
    robot = FakeRobot()
    band_pub = robot.node.create_publisher(PolygonStamped, '/klwind/band', 10)
    index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
    right_idx = [index[n] for n in RIGHT_ARM]

    def publish(broken):
        pos = np.zeros(17)
        pos[right_idx] = q
        pos[[index[n] for n in LEFT_ARM]] = left
        vel = np.zeros(17)
        if broken:
            target = pos if rng.random() < 0.5 else vel
            target[right_idx[rng.integers(7)]] = rng.choice([np.nan, np.inf, -np.inf])
        robot.pub.publish(robot.JointState(name=list(BAXTER_JOINT_STATE_NAMES),
                                           position=pos.tolist(), velocity=vel.tolist()))
        band = PolygonStamped()
        band.header.frame_id = 'base'
        pts = rng.normal(0.6, 0.05, (rng.integers(1, 10), 3))
        if rng.random() < 0.3:
            pts[0, 1] = np.nan
        band.polygon.points = [Point32(x=float(a), y=float(b), z=float(c)) for a, b, c in pts]
        band_pub.publish(band)

    planner = nodes('planner', {'model': str(small_models[1]), 'windings': 1})
    try:
        assert planner.wait_for_output('policy solved', 30)
        deadline = time.monotonic() + 20
        while not robot.commands and time.monotonic() < deadline:     # discovery
            publish(False)
            robot.spin(0.01)
        for _ in range(300):
            q = limits.clip(q + rng.normal(scale=0.01, size=7))
            publish(rng.random() < 0.5)
            robot.spin(0.01)
        mixed = len(robot.commands)
        broken_from = time.monotonic()
        while time.monotonic() < broken_from + 0.8:    # only broken states: stale after 0.2 s
            publish(True)
            robot.spin(0.01)
        clean_from = time.monotonic()
        for _ in range(100):                  # clean again: commands again
            publish(False)
            robot.spin(0.01)
        alive = planner.proc.poll() is None
    finally:
        robot.close()
    cmds = np.array([c for _, c in robot.commands])
    times = np.array([t for t, _ in robot.commands])
    assert alive and mixed > 100
    assert np.all(np.isfinite(cmds)) and np.all(limits.contains(cmds))
    # stale timeout 0.2 s, a tick and delivery: nothing after 0.35 s of broken states
    assert not np.any((times > broken_from + 0.35) & (times < clean_from))
    assert len(cmds) > mixed + 20                                  # recovered
    assert 'non-finite values dropped' in planner.output
    assert 'band polygon dropped' in planner.output


@pytest.mark.parametrize('interface,module,kind,topic', [
    ('float64_array', 'std_msgs.msg', 'Float64MultiArray',
     '/forward_position_controller/commands'),
    ('trajectory', 'trajectory_msgs.msg', 'JointTrajectory',
     '/joint_trajectory_controller/joint_trajectory'),
])
def test_other_command_interfaces(small_models, nodes, interface, module, kind, topic,
                                  rclpy_context):
    import importlib
    msg_type = getattr(importlib.import_module(module), kind)
    robot = FakeRobot(msg_type, topic)
    left = bagio.read_joint_states(DEMOS[0], LEFT_ARM).position[0]
    right = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0]
    planner = nodes('planner', {'model': str(small_models[1]), 'command_interface': interface,
                                'w_ref': 3})                    # an integer for a float
    try:
        assert planner.wait_for_output('policy solved', 30)
        deadline = time.monotonic() + 20          # discovery can take seconds on a busy host
        while len(robot.commands) <= 20 and time.monotonic() < deadline:
            robot.publish(right, left)
            robot.spin(0.01)
    finally:
        robot.close()
    assert len(robot.commands) > 20
    assert all(len(c) == 7 for _, c in robot.commands)
    assert 'w_ref 3.00' in planner.output


def closed_loop(nodes, model, windings, hand_ref, settle_ticks=150, timeout_s=120.0):
    """mock_baxter (servo, winding world) + planner; the GLI and hand distance the mock
    reports, from the planner's first command (as the main job measures) until the planner's
    step has stood at its horizon for ``settle_ticks`` ticks, and the planner's marker
    messages. The run ends on the planner's own step, not after a fixed time: on a loaded host
    the ticks come late, and a fixed window once ended a run before its horizon."""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Int32
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0].tolist()
    mock = nodes('mock_baxter', {'mode': 'servo', 'initial_right': start})
    assert mock.wait_for_output('servo mode')
    node = rclpy.create_node('closed_loop_listener')
    gli, hand, commanded, before = [], [], [], []
    node.create_subscription(Float64, '/klwind/gli',
                             lambda m: (gli if commanded else before).append(m.data), 100)
    node.create_subscription(Float64, '/klwind/hand_distance',
                             lambda m: commanded and hand.append(m.data), 100)
    node.create_subscription(JointState, '/robot/limb/right/joint_command',
                             lambda m: commanded.append(1), 100)
    from visualization_msgs.msg import MarkerArray
    markers = []
    node.create_subscription(MarkerArray, '/klwind/planner/markers',
                             lambda m: markers.append(m), 100)
    steps = []
    node.create_subscription(Int32, '/klwind/planner/step', lambda m: steps.append(m.data), 100)
    try:
        # the band's GLI before the planner exists: wait until the listener hears it (discovery
        # on a loaded host takes seconds; once, nothing was heard before the first commands
        # and the run's first GLI was already one winding in)
        deadline = time.monotonic() + 60
        while not before and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert before, 'the listener never heard the mock\'s GLI'
        nodes('planner', {'model': str(model), 'windings': windings, 'H_ref': hand_ref})
        deadline = time.monotonic() + 60
        while not commanded and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert commanded, 'the planner never commanded'
        deadline = time.monotonic() + timeout_s
        while not (len(steps) > settle_ticks and steps[-1] > 0
                   and len(set(steps[-settle_ticks:])) == 1):
            assert time.monotonic() < deadline, f'the planner stands at step {steps[-1:]}'
            rclpy.spin_once(node, timeout_sec=0.01)
    finally:
        node.destroy_node()
    # the band's GLI as the run starts (heard before the planner exists), then from the first
    # command the listener heard on (it may hear the first commands late: discovery is not
    # symmetric, and gli[0] was then already partly wound)
    return np.array(before[-1:] + gli), np.array(hand), markers


@pytest.mark.parametrize('windings', [1, 2])
def test_closed_loop_winds_the_intended_count(paper_model, nodes, windings, rclpy_context):
    from klwind_ros.data import model_file
    levels = model_file.load(paper_model).levels
    w_ref = levels['single' if windings == 1 else 'double']
    gli, hand, markers = closed_loop(nodes, paper_model, windings, 0.35)
    assert len(gli) > 500                             # the mock reported throughout
    assert round(gli[-1] - gli[0]) == windings
    assert abs(gli[-1] - w_ref) < 0.15
    assert np.max(gli) < w_ref + 0.3                  # it stops there, no extra winding
    assert np.sqrt(np.mean((hand - 0.35) ** 2)) < 0.03
    # the planner's band and object markers (10 Hz): a closed band, a 7-segment object
    assert len(markers) > 50
    band, rod = markers[-1].markers
    assert len(band.points) >= 4 and band.points[0] == band.points[-1]
    assert len(rod.points) == 8


@pytest.mark.parametrize('hand_ref', [0.20, 0.45])
def test_closed_loop_hand_distance_within_3cm(paper_model, nodes, hand_ref, rclpy_context):
    """Over DDS at the grid's short and long hand distances (0.35 m is in the test above);
    the run starts at 0.29 m."""
    gli, hand, _ = closed_loop(nodes, paper_model, 2, hand_ref)
    assert np.sqrt(np.mean((hand - hand_ref) ** 2)) < 0.03
    assert round(gli[-1] - gli[0]) == 2


def test_parameter_changes_are_validated_with_a_reason(small_models, nodes, rclpy_context):
    """A new H_ref outside the feasible range is refused with the reason; windings:=1 is taken
    and re-solves the policy."""
    import rclpy
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    planner = nodes('planner', {'model': str(small_models[1])})
    assert planner.wait_for_output('policy solved', 30)
    node = rclpy.create_node('parameter_test_client')
    try:
        client = node.create_client(SetParameters, '/planner/set_parameters')
        assert client.wait_for_service(timeout_sec=20)

        def set_one(name, value):
            if isinstance(value, float):
                pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
            elif isinstance(value, str):
                pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
            else:
                pv = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
            future = client.call_async(SetParameters.Request(
                parameters=[Parameter(name=name, value=pv)]))
            rclpy.spin_until_future_complete(node, future, timeout_sec=20)
            return future.result().results[0]

        refused = set_one('H_ref', 0.05)
        assert not refused.successful
        assert "H_ref: 0.05 m is outside the range the model can reach" in refused.reason
        # as at start: types and ranges, integers for floats included; read-only ones stay
        for name, value, reason in (('w_ref', 'high', 'parameter w_ref: expected a number'),
                                    ('weight_gli', -1, 'parameter weight_gli: -1.0 is outside'),
                                    ('H_ref', 3, 'parameter H_ref: 3.0 is outside'),
                                    ('horizon', 0, 'horizon'),
                                    ('windings', 'two', 'windings'),
                                    ('model', 'other.npz', 'read-only')):
            result = set_one(name, value)
            assert not result.successful and reason in result.reason, (name, result.reason)
        taken = set_one('windings', 1)
        assert taken.successful, taken.reason
        deadline = time.monotonic() + 20
        while planner.output.count('policy solved') < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert planner.output.count('policy solved') == 2
        assert planner.proc.poll() is None                    # alive after all of it
        assert set_one('w_ref', 2).successful                 # an integer for a float
    finally:
        node.destroy_node()


def _band_rig():
    """A robot at the demonstrations' start with a band publisher, and the planner's GLI
    source as heard: (robot, band publisher, [(time, source)], polygon(n, frame), q, left)."""
    from geometry_msgs.msg import Point32, PolygonStamped
    from std_msgs.msg import String
    left = np.array(bagio.read_joint_states(DEMOS[0], LEFT_ARM).position[0])
    q = np.array(bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0])
    robot = FakeRobot()
    band_pub = robot.node.create_publisher(PolygonStamped, '/klwind/band', 10)
    sources = []
    robot.node.create_subscription(String, '/klwind/planner/gli_source',
                                   lambda m: sources.append((time.monotonic(), m.data)), 10)

    def polygon(n, frame='base'):
        msg = PolygonStamped()
        msg.header.frame_id = frame
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        msg.polygon.points = [Point32(x=float(0.7 + 0.1 * np.cos(t)), y=float(0.1 * np.sin(t)),
                                      z=0.1) for t in a]
        return msg
    return robot, band_pub, sources, polygon, q, left


def test_band_polygons_in_another_frame_or_oversized_are_refused(small_models, nodes,
                                                                 rclpy_context):
    """Over DDS: a band polygon in another frame (camera_link) and one of 10,000 vertices are
    refused with a line naming why; the GLI feedback then comes from the belief, and the
    commands go on. A polygon in the base frame is used (the GLI source says band)."""
    robot, band_pub, sources, polygon, q, left = _band_rig()
    planner = nodes('planner', {'model': str(small_models[1]), 'windings': 1})
    try:
        assert planner.wait_for_output('policy solved', 30)
        deadline = time.monotonic() + 30
        while not robot.commands and time.monotonic() < deadline:      # discovery
            robot.publish(q, left)
            robot.spin(0.02)
        phases = {}
        for name, msg, expect in (
                ('base', polygon(20, 'base'), None),
                ('camera', polygon(20, 'camera_link'), "frame 'camera_link', not 'base'"),
                ('huge', polygon(10000, 'base'), '10000 vertices, more than band_max_vertices')):
            n0, s0 = len(robot.commands), len(sources)
            end = time.monotonic() + 1.5
            while time.monotonic() < end:
                band_pub.publish(msg)
                for _ in range(10):
                    robot.publish(q, left)
                    robot.spin(0.01)
            phases[name] = (len(robot.commands) - n0, {s for _, s in sources[s0 + 20:]})
            if expect:
                assert planner.wait_for_output(expect, 5), name
    finally:
        robot.close()
    assert phases['base'][1] == {'band'}
    for name in ('camera', 'huge'):
        count, source = phases[name]
        assert count > 50 and source == {'belief'}, (name, phases[name])


def test_a_band_polygon_that_stops_coming_is_not_used_after_band_timeout_s(small_models, nodes,
                                                                          rclpy_context):
    """Over DDS: band polygons for a while (GLI source: band), then none while the joint
    states go on: after band_timeout_s the planner says so and its GLI comes from the belief;
    polygons again: the band again."""
    robot, band_pub, sources, polygon, q, left = _band_rig()
    band = polygon(3)
    planner = nodes('planner', {'model': str(small_models[1]), 'windings': 1,
                                'band_timeout_s': 0.3})

    def run(seconds, with_band):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if with_band:
                band_pub.publish(band)
            robot.publish(q, left)
            robot.spin(0.01)

    try:
        deadline = time.monotonic() + 30
        while not any(s == 'band' for _, s in sources) and time.monotonic() < deadline:
            run(0.1, True)                                     # discovery
        assert any(s == 'band' for _, s in sources), 'the band was never used'
        stopped = time.monotonic()
        run(1.0, False)
        assert planner.wait_for_output('band polygon older than band_timeout_s 0.3 s', 5)
        after = [s for t, s in sources if t > stopped + 0.6]
        assert after and set(after) == {'belief'}, after
        again = time.monotonic()
        run(1.0, True)
        assert [s for t, s in sources if t > again + 0.5][-5:] == ['band'] * 5
    finally:
        robot.close()
