"""The controller is the planner: one config, one object, the same commands in the node and in
the core closed loop."""
import dataclasses

import numpy as np
import pytest
import yaml

from klwind_ros.core.band.world import make_world
from klwind_ros.core.control.config import PlannerConfig, parameter_specs
from klwind_ros.core.control.controller import Controller
from klwind_ros.core.robot.arm import SimulatedArm
from klwind_ros.core.simulation import run_model, simulate
from klwind_ros.data import model_file
from klwind_ros.files import load_poses

from conftest import REPO, command_listener


def test_planner_yaml_agrees_with_the_config():
    params = yaml.safe_load((REPO / 'config' / 'planner.yaml').read_text())
    params = params['planner']['ros__parameters']
    node_only = {'model', 'command_interface', 'command_topic', 'joint_states_topic',
                 'band_topic', 'band_frame_id', 'band_max_vertices', 'band_timeout_s',
                 'autostart'}
    for spec in parameter_specs():
        assert spec.name in params, spec.name
        assert params[spec.name] == spec.default and type(params[spec.name]) is \
            type(spec.default), spec.name
    assert set(params) == {s.name for s in parameter_specs()} | node_only


@pytest.mark.parametrize('changes,message', [
    ({'H_ref': 2.5}, 'parameter H_ref: 2.5 is outside'),
    ({'horizon': 0}, 'parameter horizon: 0 is outside'),
    ({'weight_gli': -1}, 'parameter weight_gli: -1.0 is outside'),        # an integer
    ({'velocity_scale': 2}, 'parameter velocity_scale: 2.0 is outside'),
    ({'w_ref': float('nan')}, 'parameter w_ref: nan is outside'),
    ({'w_ref': 'high'}, 'parameter w_ref: expected a number'),
    ({'windings': 1.5}, 'parameter windings: expected an integer'),
    ({'gli_feedback': 1}, 'parameter gli_feedback: expected true or false'),
    ({'speed': 1.0}, 'parameter speed: not a planner setting'),
])
def test_config_refuses_bad_values_naming_the_parameter(changes, message):
    with pytest.raises(ValueError, match='^' + message.replace('(', r'\(')):
        PlannerConfig().replace(**changes)


def test_integers_are_accepted_for_floats():
    assert PlannerConfig().replace(w_ref=2).w_ref == 2.0
    assert isinstance(PlannerConfig(w_ref=2).w_ref, float)


class Float32Band:
    """A world whose band polygon is what the controller would receive over DDS
    (geometry_msgs/Point32: float32 vertices); records each tick's band."""

    def __init__(self, world):
        self.world, self.geom, self.bands = world, world.geom, []

    link_frames = ()

    def update(self, right_pose, left_pose, t_s, links=None):
        state = self.world.update(right_pose, left_pose, t_s, links)
        state.band = state.band.astype(np.float32).astype(float)
        self.bands.append(state.band)
        return state


def test_node_and_simulation_command_the_same_tick_for_tick(small_model, rclpy_context):
    """The planner node, fed the measurements of a core closed-loop run (joint states and
    band polygons, through its own callbacks), publishes the commands of that run."""
    import rclpy
    from geometry_msgs.msg import Point32, PolygonStamped
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM
    from klwind_ros.planner import Planner

    model = model_file.load(small_model)
    config = PlannerConfig(windings=2, H_ref=0.30, horizon=200, settle_ticks=20)
    poses = load_poses()
    controller = Controller(model, config)
    arm = SimulatedArm(controller.limits, poses['start_right'])
    world = Float32Band(make_world('kinematic', controller.geom))
    run = simulate(controller, arm, world, poses['left_hold'], 2.5)
    assert np.isfinite(run.commands).all()

    overrides = [Parameter('model', value=str(small_model))] + [
        Parameter(f.name, value=getattr(config, f.name))
        for f in dataclasses.fields(PlannerConfig)]
    node = Planner(parameter_overrides=overrides)
    listener, got = command_listener('command_listener', depth=1000)
    try:
        deadline = 200
        while node.commands._pub.get_subscription_count() < 1 and deadline:
            rclpy.spin_once(listener, timeout_sec=0.05)
            deadline -= 1
        names = list(RIGHT_ARM + LEFT_ARM)
        for k in range(len(run.t_s)):
            polygon = PolygonStamped()
            polygon.header.frame_id = 'base'
            polygon.polygon.points = [Point32(x=float(x), y=float(y), z=float(z))
                                      for x, y, z in world.bands[k]]
            node._on_band(serialize_message(polygon))
            node._on_joint_state(JointState(
                name=names, position=list(run.measured[k]) + list(poses['left_hold']),
                velocity=list(run.velocity[k]) + [0.0] * 7))
            node._on_control_tick()
            for _ in range(400):
                if len(got) > k:
                    break
                rclpy.spin_once(listener, timeout_sec=0.01)
            assert len(got) == k + 1, f'no command at tick {k}'
    finally:
        node.destroy_node()
        listener.destroy_node()
    np.testing.assert_array_equal(np.array(got), run.commands)


def test_untrusted_measurements_never_become_commands(small_model):
    """Random streams of finite and non-finite joint states (and band polygons): every
    command is finite, inside the URDF limits and within one tick's step of the last (or of
    the measured pose, where the commands started again from it)."""
    model = model_file.load(small_model)
    controller = Controller(model, PlannerConfig(windings=1, H_ref=0.30, horizon=150))
    limits, poses = controller.limits, load_poses()
    step = limits.velocity * controller.config.velocity_scale / controller.rate_hz
    rng = np.random.default_rng(7)
    last, published, refused = None, 0, 0
    for tick in range(300):
        q = np.array(poses['start_right']) + rng.normal(0, 0.05, 7)
        qdot = rng.normal(0, 0.5, 7)
        kind = rng.integers(6)
        if kind == 0:
            q[rng.integers(7)] = rng.choice([np.nan, np.inf, -np.inf])
        elif kind == 1:
            qdot[rng.integers(7)] = np.nan
        elif kind == 2:
            q = q[:5]                                           # too few joints
        band = rng.normal(0.6, 0.1, (rng.integers(1, 12), 3))
        if rng.random() < 0.3:
            band[0, 0] = np.nan
        gli = controller.measure_gli(band, q)
        command = controller.tick(q, qdot, gli)
        if command is None:
            refused += 1
            assert kind in (0, 1, 2), tick
            continue
        published += 1
        assert np.all(np.isfinite(command)), tick
        assert limits.contains(command), tick
        if last is not None and np.any(np.abs(command - last) > step + 1e-12):
            # the measured pose beyond the lag bound of the last command: from it again
            assert np.all(np.abs(command - limits.clip(q)) <= step + 1e-12), tick
        last = command
    assert published > 100 and refused > 50
    assert controller.untrusted_ >= refused


def test_the_limiter_never_passes_a_nan_on():
    from klwind_ros.core.control.executor import CommandLimiter
    from klwind_ros.core.robot.kinematics import BaxterKinematics
    limits = BaxterKinematics().arm_limits('right')
    limiter = CommandLimiter(limits, 0.5, 0.01)
    start = np.array(load_poses()['start_right'])
    limiter.start(start)
    target = start + 0.001
    target[2] = np.nan
    out = limiter(target)
    assert np.all(np.isfinite(out)) and out[2] == start[2]
    out = limiter(start + 0.001)                   # and the joint is not stuck at NaN after
    assert np.all(np.isfinite(out)) and out[2] == pytest.approx(start[2] + 0.001)


def test_tick_settings_keep_their_durations_at_another_model_rate():
    """A 1 kHz model needs ten times the ticks for the same 10 s horizon, 1.5 s settle and
    0.15 s lookahead; at 100 Hz nothing changes; other settings are kept."""
    config = PlannerConfig(windings=2, H_ref=0.3)
    fast = config.scaled_to(1000.0)
    assert (fast.horizon, fast.settle_ticks, fast.lookahead) == (10000, 1500, 150)
    assert fast.seconds(1000.0) == config.seconds(100.0) == 10.0
    assert (fast.windings, fast.H_ref, fast.weight_gli) == (2, 0.3, config.weight_gli)
    assert config.scaled_to(100.0) == config
    with pytest.raises(ValueError, match='rate'):
        config.scaled_to(0.0)


def test_h_ref_beyond_what_the_model_can_reach_is_refused(paper_model):
    """The commands are convex combinations of the states' poses: a hand distance beyond
    the states' (0.55 m: the demonstrations wound at 0.20 to 0.50 m) is refused at start and
    as a change, naming the range; the ends of the demonstrated range are accepted."""
    model = model_file.load(paper_model)
    controller = Controller(model, PlannerConfig(windings=2, H_ref=0.35))
    lo, hi = controller.hand_range_m
    hands = model.state_hand_distance_m
    assert lo == pytest.approx(max(hands.min(), controller.geom.rest_length_m))
    assert hi == pytest.approx(hands.max()) and 0.45 < hi < 0.55
    for bad in (0.55, hi + 0.005, lo - 0.005):
        with pytest.raises(ValueError, match=rf'H_ref: {bad} m is outside the range the model '
                           rf'can reach, \[{lo:.3f}, {hi:.3f}\] m'):
            controller.retarget(controller.config.replace(H_ref=bad))
    assert controller.config.H_ref == 0.35                 # a refused change changes nothing
    for good in (0.20, 0.45, 0.49):
        controller.check(controller.config.replace(H_ref=good))


def test_a_slower_control_rate_advances_the_policy_by_the_model_ticks_elapsed(paper_model):
    """At 50 Hz on the 100 Hz model each control tick advances the policy two model ticks
    (and the filter predicts two steps): the run has half the ticks and still winds twice
    within the targets; a rate that does not divide the model rate is refused by name."""
    model = model_file.load(paper_model)
    config = PlannerConfig(windings=2, H_ref=0.35, control_rate_hz=50.0)
    run, ctrl = run_model(model, config)
    assert ctrl.tick_hz == 50.0 and len(run.t_s) == 650
    assert ctrl.t == config.horizon                       # the 10 s horizon in 500 ticks
    assert run.windings(model.levels) == 2 and run.hand_rmse_m(0.35) < 0.03
    assert abs(run.gli[-1] - ctrl.w_ref_) < 0.15
    with pytest.raises(ValueError, match='parameter control_rate_hz: 30 Hz does not divide'):
        ctrl.retarget(config.replace(control_rate_hz=30.0))


def _follow(controller, q, ticks):
    """``ticks`` commands with a perfect servo (the measured pose is the last command)."""
    for _ in range(ticks):
        command = controller.tick(q, np.zeros(7))
        q = command
    return q


def test_a_retarget_and_a_pause_start_again_from_the_measured_pose(small_model):
    """After new settings (a re-solve) and after a pause in the measurements, the first
    command is within one velocity-limited step of the measured pose, even where that pose
    is within the lag bound of the last command (so only the new start can explain it)."""
    model = model_file.load(small_model)
    controller = Controller(model, PlannerConfig(windings=1, H_ref=0.30))
    step = controller.limiter.step_rad
    assert np.all(step * 5 < controller.limiter.lag_bound_rad)
    _follow(controller, np.array(load_poses()['start_right']), 40)    # under way
    away = np.zeros(7)
    away[[0, 3, 5]] = [0.1, -0.1, 0.1]               # within the lag bound, many steps
    assert np.all(np.abs(away) < controller.limiter.lag_bound_rad)
    for change in (lambda: controller.retarget(controller.config.replace(H_ref=0.35)),
                   controller.pause):
        last = controller.limiter.last.copy()
        change()
        measured = controller.limits.clip(last + away)
        first = controller.tick(measured, np.zeros(7))
        assert np.all(np.abs(first - measured) <= step + 1e-12), np.abs(first - measured)
        _follow(controller, first, 20)
    assert controller.lag_restarts_ == 0


def test_the_belief_follows_the_measured_joints(small_model):
    """One tick at a state's own pose puts the belief near that pose: its expected pose
    lies closer to the measurement than the states' average does (a filter without the
    joints' likelihood would stay at its prior, that average)."""
    model = model_file.load(small_model)
    means = model.hmm.means_[:, :7]
    average = means.mean(axis=0)
    far = np.argsort(-np.abs(means - average).max(axis=1))[:5]
    for k in far:
        controller = Controller(model, PlannerConfig(windings=1, H_ref=0.30))
        controller.tick(means[k], np.zeros(7))
        expected = controller.executor.belief @ means
        assert np.abs(expected - means[k]).max() < 0.25 * np.abs(average - means[k]).max(), k


def test_the_hand_distance_target_moves_the_hand(small_model):
    """The running cost on the hand distance, alone (no hand-distance shift): the core loop
    at H_ref 0.22 m ends with the hands closer than at 0.45 m."""
    model = model_file.load(small_model)
    ends = []
    for hand_ref in (0.22, 0.45):
        run, _ = run_model(model, PlannerConfig(windings=1, H_ref=hand_ref,
                                                hand_shift_max_m=0.0), seconds=10.0)
        ends.append(float(np.mean(run.hand_m[-100:])))
    assert ends[1] - ends[0] > 0.05, ends


def test_the_benches_settings_are_read_as_their_types():
    """``--set`` of the benches (data.cli.parse_settings): a boolean from 'false' is False
    (the benches' own parser once read it as float('false') and failed), an integer stays
    one, an unknown name or an unreadable value is one ValueError naming the item."""
    from klwind_ros.data.cli import parse_settings
    got = parse_settings(['hand_shift_when_wound=false', 'gli_feedback=true', 'horizon=1700',
                          'filter_sd_rad=0'])
    assert got == {'hand_shift_when_wound': False, 'gli_feedback': True, 'horizon': 1700,
                   'filter_sd_rad': 0.0}
    assert type(got['horizon']) is int and type(got['filter_sd_rad']) is float
    PlannerConfig(**got)
    for bad in ('bogus=1', 'horizon=1.5', 'gli_feedback=maybe', 'horizon'):
        with pytest.raises(ValueError, match=bad.split('=')[0]):
            parse_settings([bad])
