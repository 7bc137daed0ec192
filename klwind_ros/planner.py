"""planner: latent KL control of the right arm, with live GLI feedback, safe on a real Baxter.

  ros2 run klwind_ros planner --ros-args -p model:=model.npz -p w_ref:=2.2 -p H_ref:=0.35

At start it loads the model (the trainer's .npz) and solves the finite-horizon KL control
problem (horizon T ticks at the model rate). The costs are weight_hand * (H_ref - H)^2 per
tick and weight_gli * (w_ref - w)^2 at the end, per latent state, from the states' expected
hand distance and GLI; with ``settle_ticks`` the terminal cost also runs over the last ticks,
so the target is reached that long before the end (see core.klcontrol.solve for why).
``windings:=1|2`` sets w_ref to the model's measured level instead.
Each tick it filters the latent belief with the joint states and the measured GLI (from the
band polygon on ``band_topic`` where one is published) and publishes a right-arm position
command. See :mod:`klwind_ros.core.executor` for the rule and why.

Safety (design notes, section 8): every command is inside the URDF limits and moves no joint
faster than velocity_scale times its velocity limit. The first command is the measured pose
(within one tick's motion). No command is published while the joint states are older than
``stale_timeout_s``: the real arm then holds by itself after 0.2 s. The planner refuses to
start without a loadable model and publishes nothing until it has the right-arm joints.
After the horizon it holds its last command.
"""
from __future__ import annotations

import time

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, Int32, String

from . import model_file
from .core.executor import CommandLimiter, LatentExecutor
from .core.gli import gli as gli_of
from .core.joints import LEFT_ARM, RIGHT_ARM, JointStateMerger
from .core.kinematics import BaxterKinematics
from .core.klcontrol import quadratic_costs, solve
from .core.scene import rod_polyline, scene_from_dict
from .nodeutil import ConfigError, declare, run
from .winding_topics import BAND_TOPIC, polygon_points, scene_markers

INTERFACES = {
    'joint_state': '/robot/limb/right/joint_command',
    'baxter': '/robot/limb/right/joint_command',
    'float64_array': '/forward_position_controller/commands',
    'trajectory': '/joint_trajectory_controller/joint_trajectory',
}
POSITION_MODE = 1
MARKER_RATE_HZ = 10.0
HAND_MARGIN_M = 0.05


class Planner(Node):
    """Publishes right-arm position commands from a latent KL control policy."""

    def __init__(self) -> None:
        super().__init__('planner')
        path = declare(self, 'model', '', 'Model file written by the trainer (.npz).')
        if not path:
            raise ConfigError('parameter model: required (a .npz written by the trainer)')
        try:
            self.model = model_file.load(path)
        except ValueError as exc:
            raise ConfigError(f'parameter model: {exc}') from None
        levels = self.model.levels
        h_range = self.model.header.get('hand_distance_range_m', [0.0, np.inf])
        self.geom = scene_from_dict(self.model.header['scene'])
        # taut (at least the rest length) and at most 5 cm beyond what was demonstrated
        self.hand_range = (self.geom.rest_length_m, h_range[1] + HAND_MARGIN_M)
        self.w_ref = declare(self, 'w_ref', 2.9, 'Target GLI at the end of the horizon.',
                             float_range=(-100.0, 100.0))
        self.windings = declare(self, 'windings', 0, 'Windings to reach (1 or 2): sets w_ref to '
                                "the model's measured level; 0 uses w_ref.", int_range=(0, 2))
        self.hand_ref = declare(self, 'H_ref', 0.35, 'Target hand distance, m.',
                                float_range=(0.0, 2.0))
        self.horizon = declare(self, 'horizon', 1000, 'Horizon T, ticks at the model rate.',
                               int_range=(1, 100000))
        self.weight_hand = declare(self, 'weight_hand', 50.0,
                                   'Running cost weight on (H_ref - H)^2, per m^2.',
                                   float_range=(0.0, 1e6))
        self.weight_gli = declare(self, 'weight_gli', 2000.0,
                                  'Terminal cost weight on (w_ref - w)^2.',
                                  float_range=(0.0, 1e6))
        self.settle_ticks = declare(self, 'settle_ticks', 150,
                                    'Reach w_ref this many ticks before the end of the '
                                    'horizon and hold it (0: the paper\'s problem).',
                                    int_range=(0, 100000))
        self.lookahead = declare(self, 'lookahead', 15, 'Command this many ticks ahead.',
                                 int_range=(1, 1000))
        self.gli_sigma = declare(self, 'gli_sigma', 0.1,
                                 'Trust in the measured GLI (std of its likelihood).',
                                 float_range=(1e-3, 100.0))
        self.observe_velocities = declare(self, 'observe_velocities', False,
                                          'Filter the belief with the joint velocities too '
                                          '(default: positions only, see core.executor).')
        self.velocity_scale = declare(self, 'velocity_scale', 0.5,
                                      'Fraction of the URDF velocity limits commands may use.',
                                      float_range=(1e-3, 1.0))
        self.stale_timeout_s = declare(self, 'stale_timeout_s', 0.2,
                                       'No command while joint states are older than this, s.',
                                       float_range=(1e-3, 10.0))
        self.rate_hz = float(self.model.header['rate_hz'])
        interface = declare(self, 'command_interface', 'joint_state',
                            f'One of {list(INTERFACES)}.')
        if interface not in INTERFACES:
            raise ConfigError(f'parameter command_interface: {interface!r} is not one of '
                              f'{list(INTERFACES)}')
        topic = declare(self, 'command_topic', '', 'Command topic (default per interface).')
        joint_topic = declare(self, 'joint_states_topic', '/robot/joint_states',
                              'Joint states of the robot.')
        band_topic = declare(self, 'band_topic', BAND_TOPIC,
                             'Measured band polygon (geometry_msgs/PolygonStamped).')
        self.w_ref = self._target_gli(self.windings, self.w_ref)
        self._check_refs(self.w_ref, self.hand_ref)
        self._make_publisher(interface, topic or INTERFACES[interface])
        self.kin = BaxterKinematics()
        self.limits = self.kin.arm_limits('right')
        self.merger = JointStateMerger()
        self._last_state = None          # monotonic time of the last right-arm joint state
        self._band = None
        self._stale = False
        self.published = 0
        self._solve()
        sensor_qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, joint_topic, self._on_joint_state, sensor_qos)
        from geometry_msgs.msg import PolygonStamped
        self.create_subscription(PolygonStamped, band_topic, self._on_band, sensor_qos)
        self._pub_step = self.create_publisher(Int32, '/klwind/planner/step', 10)
        self._pub_cost = self.create_publisher(Float64, '/klwind/planner/cost_to_go', 10)
        self._pub_gli = self.create_publisher(Float64, '/klwind/planner/gli', 10)
        self._pub_gli_source = self.create_publisher(String, '/klwind/planner/gli_source', 10)
        self._pub_hand = self.create_publisher(Float64, '/klwind/planner/hand_distance', 10)
        from visualization_msgs.msg import MarkerArray
        self._pub_markers = self.create_publisher(MarkerArray, '/klwind/planner/markers', 10)
        self._marker_every = max(int(round(self.rate_hz / MARKER_RATE_HZ)), 1)
        self._ticks = 0
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.create_timer(1.0 / self.rate_hz, self._on_control_tick)
        self.get_logger().info(
            f'model {path}: {self.model.n_states} states, levels {levels["single"]:.2f} / '
            f'{levels["double"]:.2f}; w_ref {self.w_ref:.2f}, H_ref {self.hand_ref:.2f} m, '
            f'T {self.horizon} at {self.rate_hz:g} Hz, {interface} on {self._topic}')

    # set-up -------------------------------------------------------------------------------
    def _target_gli(self, windings: int, w_ref: float) -> float:
        """w_ref, or the model's measured level when ``windings`` (1 or 2) is set."""
        if windings:
            return float(self.model.levels['single' if windings == 1 else 'double'])
        return float(w_ref)

    def _check_refs(self, w_ref: float, hand_ref: float) -> None:
        if not np.isfinite(w_ref):
            raise ConfigError(f'parameter w_ref: must be finite, got {w_ref}')
        lo, hi = self.hand_range
        if not lo <= hand_ref <= hi:
            raise ConfigError(f'parameter H_ref: {hand_ref} m is outside the band\'s feasible '
                              f'range [{lo:.3f}, {hi:.3f}] m (rest length to 5 cm beyond '
                              'the largest demonstrated)')

    def _make_publisher(self, interface: str, topic: str) -> None:
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._interface, self._topic = interface, topic
        if interface == 'baxter':
            try:
                from baxter_core_msgs.msg import JointCommand
            except ImportError as exc:
                raise ConfigError('parameter command_interface: baxter needs the '
                                  f'baxter_core_msgs package, which is not importable ({exc})'
                                  ) from None
            self._msg_type = JointCommand
        elif interface == 'float64_array':
            self._msg_type = Float64MultiArray
        elif interface == 'trajectory':
            from trajectory_msgs.msg import JointTrajectory
            self._msg_type = JointTrajectory
        else:
            self._msg_type = JointState
        self._pub = self.create_publisher(self._msg_type, topic, qos)

    def _solve(self) -> None:
        t0 = time.perf_counter()
        q, g = quadratic_costs(self.model.state_hand_distance_m, self.model.state_gli,
                               self.hand_ref, self.w_ref, self.weight_hand, self.weight_gli)
        self.policy = solve(self.model.hmm.transmat_, q, g, self.horizon,
                            min(self.settle_ticks, self.horizon))
        self.latent = LatentExecutor(self.model.hmm, self.policy, self.lookahead,
                                     self.model.state_gli, self.gli_sigma,
                                     self.observe_velocities)
        self.limiter = CommandLimiter(self.limits, self.velocity_scale, 1.0 / self.rate_hz)
        self.get_logger().info(f'policy solved in {time.perf_counter() - t0:.2f} s')

    def _on_set_parameters(self, params) -> SetParametersResult:
        values = {p.name: p.value for p in params}
        try:
            w_ref = self._target_gli(values.get('windings', self.windings),
                                     values.get('w_ref', self.get_parameter('w_ref').value))
            hand = float(values.get('H_ref', self.hand_ref))
            self._check_refs(w_ref, hand)
        except (ConfigError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params) -> None:
        """A new target re-solves the policy and restarts from the measured pose."""
        names = {p.name for p in params}
        for name, attr in (('w_ref', 'w_ref'), ('H_ref', 'hand_ref'), ('windings', 'windings'),
                           ('weight_hand', 'weight_hand'), ('weight_gli', 'weight_gli')):
            if name in names:
                setattr(self, attr, self.get_parameter(name).value)
        if names & {'w_ref', 'H_ref', 'windings', 'weight_hand', 'weight_gli'}:
            self.w_ref = self._target_gli(self.windings, self.get_parameter('w_ref').value)
            self._check_refs(self.w_ref, float(self.hand_ref))
            self._solve()

    # messages -----------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        self.merger.update(list(msg.name), list(msg.position), list(msg.velocity))
        if self.merger.has(RIGHT_ARM) and all(n in msg.name for n in RIGHT_ARM):
            self._last_state = time.monotonic()

    def _on_band(self, msg) -> None:
        self._band = polygon_points(msg)

    def _measured_gli(self, right: np.ndarray) -> tuple[float | None, np.ndarray | None]:
        """GLI of the measured band and the object at ``right``, and the object polyline;
        (None, None) without a band polygon."""
        if self._band is None or len(self._band) < 3:
            return None, None
        pose, = self.kin.frame_poses(['right_gripper'], right=right)
        rod = rod_polyline(pose, self.geom)
        return gli_of(self._band, rod, closed_a=True), rod

    # control ------------------------------------------------------------------------------
    def _on_control_tick(self) -> None:
        if self._last_state is None:
            self.get_logger().info('waiting for joint states with all right-arm joints',
                                   throttle_duration_sec=5.0)
            return
        if time.monotonic() - self._last_state > self.stale_timeout_s:
            if not self._stale:
                self.get_logger().warning('joint states are stale: holding (no commands)')
            self._stale = True
            return
        self._stale = False
        right = self.merger.positions(RIGHT_ARM)
        velocity = self.merger.velocities(RIGHT_ARM)
        if velocity is None:
            velocity = np.zeros(7)
        measured, rod = self._measured_gli(right)
        if rod is not None and self._ticks % self._marker_every == 0:
            self._pub_markers.publish(scene_markers(self._band, rod,
                                                    self.get_clock().now().to_msg()))
        self._ticks += 1
        if self.limiter.last is None:
            self.limiter.start(right)
        if self.latent.t < self.policy.horizon:
            self.latent.update(np.r_[right, velocity], measured)
            command = self.limiter(self.latent.command())
        else:
            command = self.limiter.last
        self._publish_command(command)
        gli = measured if measured is not None else self.latent.expected(self.model.state_gli)
        self._pub_step.publish(Int32(data=int(self.latent.t)))
        self._pub_cost.publish(Float64(data=self.latent.cost_to_go()))
        self._pub_gli.publish(Float64(data=float(gli)))
        self._pub_gli_source.publish(String(data='band' if measured is not None else 'belief'))
        if self.merger.has(LEFT_ARM):
            self._pub_hand.publish(Float64(data=self.kin.hand_distance(
                right, self.merger.positions(LEFT_ARM))))

    def _publish_command(self, command: np.ndarray) -> None:
        values = [float(v) for v in command]
        if self._interface == 'float64_array':
            msg = Float64MultiArray(data=values)
        elif self._interface == 'trajectory':
            from builtin_interfaces.msg import Duration
            from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
            msg = JointTrajectory(joint_names=list(RIGHT_ARM))
            nanosec = int(1e9 / self.rate_hz)
            msg.points = [JointTrajectoryPoint(positions=values,
                                               time_from_start=Duration(sec=0, nanosec=nanosec))]
        elif self._interface == 'baxter':
            msg = self._msg_type(mode=POSITION_MODE, command=values, names=list(RIGHT_ARM))
        else:
            msg = JointState(name=list(RIGHT_ARM), position=values)
            msg.header.stamp = self.get_clock().now().to_msg()
        self._pub.publish(msg)
        self.published += 1


def main(args=None) -> int:
    return run(Planner, args)


if __name__ == '__main__':
    raise SystemExit(main())
