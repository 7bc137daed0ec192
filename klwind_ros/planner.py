"""planner: latent KL control of the right arm, with live GLI feedback, safe on a real Baxter.

  ros2 run klwind_ros planner --ros-args -p model:=model.npz -p w_ref:=2.2 -p H_ref:=0.35

The node is parameters -> :class:`PlannerConfig` -> :class:`Controller` -> messages: it loads
the model (the trainer's .npz), declares the planner's settings from
:mod:`klwind_ros.core.control.config` (defaults in ``config/planner.yaml``), and each tick at
the model rate gives the controller the latest joint states and band polygon and publishes the
command it returns. The control itself (belief filter, command rule, limits, hold after the
horizon) is :mod:`klwind_ros.core.control.controller`, shared with the core closed loop.

Safety (design notes, section 8): every command is inside the URDF limits and moves no joint
faster than velocity_scale times its velocity limit; the first is the measured pose. No
command while joint states are older than ``stale_timeout_s`` (the real arm then holds by
itself after 0.2 s), or when they cannot be trusted (non-finite values; joint states that
lack right-arm positions, or name a joint twice, do not count as fresh). After such a pause,
and whenever the arm is further from the last command than it can lag behind it
(``servo_lag_s``), the commands start again from the measured pose. Band polygons in another
frame than ``band_frame_id`` or with more than ``band_max_vertices`` are refused. The node
refuses to start without a loadable model. A setting changed at run time is checked like one
given at start; a refused change names the parameter and the reason, and the node goes on
with its previous settings. The arm's limits (``velocity_scale``, ``stale_timeout_s``, the lag
bound), the interface, the topics and the model are fixed at start.

A managed (lifecycle) node: ``configure``, ``activate`` (arm), ``deactivate`` (disarm),
``cleanup``, through the standard lifecycle services; ``autostart`` (default true) configures
and activates it at start.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
from geometry_msgs.msg import PolygonStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Int32, String
from visualization_msgs.msg import MarkerArray

from . import topics
from .core.band.levels import levels_text
from .core.control.config import PlannerConfig, names, parameter_specs
from .core.control.controller import Controller, describe_target
from .core.robot.joints import LEFT_ARM, RIGHT_ARM, JointStateMerger
from .data import model_file
from .data.default_model import default_model
from .data.profiles import read_model_profile
from .data.polygon_cdr import read_polygon_stamped
from .ros.band_topics import FRAME_ID, scene_markers
from .ros.commands import INTERFACES, CommandPublisher
from .ros.nodeutil import ConfigError, declare, declare_spec, node_help, run

MARKER_RATE_HZ = 10.0
#: A horizon shorter than this is warned about (the demonstrations wind in about 10 s), s.
SHORT_HORIZON_S = 5.0
#: Settings fixed at start (read-only parameters).
FIXED_SETTINGS = ('control_rate_hz', 'velocity_scale', 'stale_timeout_s', 'servo_lag_s',
                  'servo_lag_margin_rad')
#: The interfaces that drive real hardware: they need a model the user names.
REAL_ROBOT_INTERFACES = ('baxter', 'float64_array', 'trajectory')
#: Band polygons with more vertices are refused: the GLI costs a segment pair per vertex and
#: object segment each tick, and a contact polygon has a few dozen (the paper's has 7).
BAND_MAX_VERTICES = 500
SENSOR_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)


class Planner(LifecycleNode):
    """Publishes right-arm position commands from a latent KL control policy, as a managed
    (lifecycle) node: ``configure`` loads the model and solves the policy, ``activate``
    starts commanding from the measured pose, ``deactivate`` stops at once and keeps the
    policy, ``cleanup`` lets the model go. With ``autostart`` (the default) the node
    configures and activates itself at start, and an error there ends it with one line."""

    def __init__(self, **node_options) -> None:
        super().__init__('planner', **node_options)
        self._model_param = declare(self, 'model', '', 'Model file written by the trainer '
                                    '(.npz); empty: the default model, trained once from the '
                                    'shipped demonstrations. Fixed at start.')
        # the model's world profile gives the settings' defaults (a physics model runs with
        # the physics settings without a params file); an explicit parameter still wins
        self._profile_defaults = self._read_profile(self._model_param)
        # the safety limits and the control rate (it sets the timer) are fixed at start
        for spec in parameter_specs():
            fixed = spec.name in FIXED_SETTINGS
            if spec.name in self._profile_defaults:
                spec = dataclasses.replace(spec, default=self._profile_defaults[spec.name])
            declare_spec(self, spec, read_only=fixed,
                         description=spec.description + (' Fixed at start.' if fixed else ''))
        self._interface = declare(self, 'command_interface', 'joint_state',
                                  f'One of {list(INTERFACES)}. Fixed at start.')
        self._command_topic = declare(self, 'command_topic', '',
                                      'Command topic (default per interface).')
        joint_topic = declare(self, 'joint_states_topic', topics.JOINT_STATES,
                              'Joint states of the robot.')
        band_topic = declare(self, 'band_topic', topics.BAND,
                             'Measured band polygon (geometry_msgs/PolygonStamped).')
        self._band_frame = declare(self, 'band_frame_id', FRAME_ID,
                                   'The frame band polygons must be in (the robot base): '
                                   'polygons in another frame are refused.')
        self._band_max = declare(self, 'band_max_vertices', BAND_MAX_VERTICES,
                                 'Band polygons with more vertices are refused (the GLI '
                                 'feedback costs a tick time in proportion).',
                                 int_range=(3, 100000))
        self._band_timeout_s = declare(self, 'band_timeout_s', 0.5,
                                       'A band polygon older than this, s, is no longer used '
                                       'for the GLI feedback (the belief\'s GLI then).',
                                       float_range=(0.01, 60.0))
        autostart = declare(self, 'autostart', True,
                            'Configure and activate at start (false: wait for the lifecycle '
                            'services, as an operator arms the robot).')
        if not self._band_frame:
            raise ConfigError('parameter band_frame_id: must name a frame, got \'\'')
        self.merger = JointStateMerger()
        self._last_state = None          # monotonic time of the last trusted right-arm state
        self._band = None
        self._band_s = 0.0               # monotonic time the band polygon came
        self._stale = False
        self._pending: PlannerConfig | None = None
        self.controller: Controller | None = None
        self.commands: CommandPublisher | None = None
        self._outputs: list = []         # what configure made: publishers and the timer
        self._active = False
        self._configure_error = ''
        self._starting = False
        # inputs subscribed BEST_EFFORT: both reliable and best-effort publishers are heard;
        # they are heard in every state, so that a freshly activated planner has the pose
        self.create_subscription(JointState, joint_topic, self._on_joint_state, SENSOR_QOS)
        # raw: the polygon's frame and size are checked before its vertices are read
        self.create_subscription(PolygonStamped, band_topic, self._on_band, SENSOR_QOS,
                                 raw=True)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        if autostart:           # an error ends the node with its one line (no log line too)
            self._starting = True
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise ConfigError(self._configure_error)
            self._starting = False
            self.trigger_activate()

    # lifecycle ----------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the model and solve the policy; on an error stay unconfigured, saying why."""
        try:
            self._configure()
        except Exception as exc:             # noqa: BLE001 (the reason, never a traceback)
            self._configure_error = str(exc) if isinstance(exc, ConfigError) else \
                f'configure failed: {type(exc).__name__}: {exc}'
            if not self._starting:
                self.get_logger().error(f'not configured: {self._configure_error}')
            self._release()
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start commanding: the policy from its beginning, the commands from the measured
        pose (wherever the arm was moved while the planner was inactive)."""
        self.controller.restart()
        self._active = True
        self.get_logger().info('active: commanding from the measured pose')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop commanding at once (the robot holds after its command timeout); the policy is
        kept for the next activation."""
        self._active = False
        self.get_logger().info('inactive: no commands (the robot holds by itself)')
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self.get_logger().info('unconfigured: the model and the policy are released')
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._active = False
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _configure(self) -> None:
        model, path = self._load_model(self._model_param)
        values = {s.name: self.get_parameter(s.name).value for s in parameter_specs()}
        try:
            self.controller = Controller(model, PlannerConfig(**values))
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        c = self.controller
        self.commands = CommandPublisher(self, self._interface, self._command_topic, c.tick_hz)
        pub = self.create_publisher
        self._pub_step = pub(Int32, topics.PLANNER_STEP, 10)
        self._pub_cost = pub(Float64, topics.PLANNER_COST_TO_GO, 10)
        self._pub_gli = pub(Float64, topics.PLANNER_GLI, 10)
        self._pub_gli_source = pub(String, topics.PLANNER_GLI_SOURCE, 10)
        self._pub_hand = pub(Float64, topics.PLANNER_HAND_DISTANCE, 10)
        self._pub_markers = pub(MarkerArray, topics.PLANNER_MARKERS, 10)
        self._marker_every = max(int(round(c.tick_hz / MARKER_RATE_HZ)), 1)
        self._ticks = 0
        timer = self.create_timer(1.0 / c.tick_hz, self._on_control_tick)
        self._outputs = [self.commands.publisher, self._pub_step, self._pub_cost, self._pub_gli,
                         self._pub_gli_source, self._pub_hand, self._pub_markers, timer]
        if self._profile_text:         # once configured: a refused start has its one line
            self.get_logger().info(self._profile_text)
        self.get_logger().info(
            f'model {path}: {model.n_states} states, levels {levels_text(c.levels)}; '
            f'w_ref {c.w_ref_:.2f}, H_ref {c.config.H_ref:.2f} m, '
            f'T {c.config.horizon} ticks ({c.config.seconds(c.rate_hz):g} s) at {c.rate_hz:g} '
            f'Hz, control at {c.tick_hz:g} Hz, {self._interface} on {self.commands.topic}')
        self._log_solved()

    def _release(self) -> None:
        """Undo what configure made (nothing is published after this)."""
        for entity in self._outputs:
            if hasattr(entity, 'cancel'):
                entity.cancel()
                self.destroy_timer(entity)
            else:
                self.destroy_publisher(entity)
        self._outputs, self.commands, self.controller = [], None, None

    def destroy_node(self) -> None:
        # rclpy's lifecycle services belong to its C state machine, which destroy_node leaves
        # alive until garbage collection: a destroyed planner in a process that goes on (a
        # test's) kept answering nothing on /planner/change_state and took other planners'
        # requests with it
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()

    def _lifecycle_state(self) -> str:
        return self._state_machine.current_state[1]

    def _read_profile(self, path: str) -> dict:
        """The planner settings of the model's world profile (read from its header alone, before
        the settings are declared); {} for the default model, whose profile is the defaults.
        A file that cannot be read is left to configure, which names what is wrong."""
        self._profile_text = ''
        if not path:
            return {}
        try:
            profile = read_model_profile(path)
        except ValueError:
            return {}
        # said once configured: a broken file or a refused setting gets its one line only
        given = ', '.join(f'{k} {v}' for k, v in sorted(profile.planner.items()))
        self._profile_text = profile.note or (
            f'model {path}: the {profile.name} world profile\'s settings: {given} (explicit '
            'parameters win)' if given else '')
        defaults = {}
        for spec in parameter_specs():
            if spec.name in profile.planner:
                value = profile.planner[spec.name]
                # a float setting written as an integer (1 for 1.0) keeps the float type
                if isinstance(spec.default, float) and isinstance(value, int) \
                        and not isinstance(value, bool):
                    value = float(value)
                defaults[spec.name] = value
        return defaults

    def _load_model(self, path: str):
        if not path and self._interface in REAL_ROBOT_INTERFACES:
            raise ConfigError(
                f'parameter model: none given, and the default model (trained on the simulated '
                f'demonstrations) does not command a real robot (command_interface '
                f'{self._interface}): give -p model:=FILE.npz, trained on your demonstrations')
        if path:
            try:
                return model_file.load(path), path
            except ValueError as exc:
                raise ConfigError(f'parameter model: {exc}') from None
        try:
            model, cached = default_model(log=self.get_logger().info)
        except (ValueError, OSError) as exc:
            raise ConfigError(f'parameter model: none given, and the default model cannot '
                              f'be built: {exc}') from None
        self.get_logger().info(
            f'model: none given, using the default model (the trainer\'s defaults on the '
            f'{len(model.header["data"])} shipped demonstrations), cached at {cached}; '
            '-p model:=FILE.npz gives another')
        return model, str(cached)

    def _log_solved(self) -> None:
        text, between = describe_target(self.controller.w_ref_, self.controller.levels)
        if between:
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)
        self.get_logger().info(f'policy solved in {self.controller.solve_seconds_:.2f} s')
        c = self.controller
        if c.config.seconds(c.rate_hz) < SHORT_HORIZON_S:
            scaled = c.config.scaled_to(c.rate_hz)
            self.get_logger().warning(
                f'horizon {c.config.horizon} ticks is {c.config.seconds(c.rate_hz):g} s at this '
                f'model\'s {c.rate_hz:g} Hz; the demonstrations wind in about 10 s (the '
                f'defaults are for 100 Hz: horizon:={scaled.horizon} settle_ticks:='
                f'{scaled.settle_ticks} lookahead:={scaled.lookahead} keep their durations)')

    # parameters ---------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        """Check a change as a start value would be; refuse it with the reason otherwise.
        Changes are taken while unconfigured (the next configure reads them), inactive or
        active (the policy is solved again), never in the middle of a transition."""
        changes = {p.name: p.value for p in params if p.name in names()}
        if not changes:
            return SetParametersResult(successful=True)
        state = self._lifecycle_state()
        if state not in ('unconfigured', 'inactive', 'active'):
            return SetParametersResult(successful=False, reason=(
                f'parameter {next(iter(changes))}: the planner is {state}; settings change '
                'while it is unconfigured, inactive or active'))
        try:
            if self.controller is None:
                current = {s.name: self.get_parameter(s.name).value for s in parameter_specs()}
                PlannerConfig(**current).replace(**changes)
                return SetParametersResult(successful=True)
            candidate = self.controller.config.replace(**changes)
            self.controller.check(candidate)
        except Exception as exc:             # noqa: BLE001 (a refusal, never a crash)
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = candidate
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params) -> None:
        """A new setting re-solves the policy and restarts from the measured pose."""
        candidate, self._pending = self._pending, None
        if candidate is None or self.controller is None:
            return
        try:
            self.controller.retarget(candidate)
            self._log_solved()
        except Exception as exc:             # noqa: BLE001 (checked already; keep running)
            self.get_logger().error(f'new settings not applied: {exc}')

    # messages -----------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        """Merge a joint state; only one that carries every right-arm position, each name
        once, refreshes the stale clock (an empty ``position`` or a gripper message does
        not)."""
        names_, position, velocity = list(msg.name), list(msg.position), list(msg.velocity)
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(velocity))):
            self.get_logger().warning('joint state with non-finite values dropped',
                                      throttle_duration_sec=1.0)
            return
        try:
            updated = self.merger.update(names_, position, velocity)
        except ValueError as exc:
            self.get_logger().warning(f'joint state dropped: {exc}', throttle_duration_sec=1.0)
            return
        if all(n in updated for n in RIGHT_ARM):
            self._last_state = time.monotonic()

    def _on_band(self, data: bytes) -> None:
        """Keep a band polygon (its serialized bytes) for the GLI feedback, or refuse it (no
        feedback until the next good one): not a PolygonStamped, another frame than
        ``band_frame_id``, more vertices than ``band_max_vertices`` (known from the count,
        before the vertices are read: a huge polygon costs the callback nothing), fewer
        than 3, or non-finite ones."""
        try:
            raw = read_polygon_stamped(data, self._band_max)
        except ValueError as exc:
            self._refuse_band(f'unreadable: {exc}')
            return
        if raw.frame_id != self._band_frame:
            self._refuse_band(f'frame {raw.frame_id!r}, not {self._band_frame!r} (no '
                              'transform is applied)')
            return
        if raw.points is None:
            self._refuse_band(f'{raw.count} vertices, more than band_max_vertices '
                              f'{self._band_max}')
            return
        bad = int((~np.isfinite(raw.points)).any(axis=1).sum())
        if raw.count < 3 or bad:
            self._refuse_band(f'{raw.count} vertices, {bad} non-finite')
            return
        self._band, self._band_s = raw.points, time.monotonic()

    def _refuse_band(self, why: str) -> None:
        self.get_logger().warning(f'band polygon dropped ({why})', throttle_duration_sec=1.0)
        self._band = None

    # control ------------------------------------------------------------------------------
    def _on_control_tick(self) -> None:
        if not self._active:
            return
        if self._last_state is None:
            self.get_logger().info('waiting for joint states with all right-arm joints',
                                   throttle_duration_sec=5.0)
            return
        if time.monotonic() - self._last_state > self.controller.config.stale_timeout_s:
            if not self._stale:
                self.get_logger().warning('joint states are stale: holding (no commands); '
                                          'the next command starts from the measured pose')
                self.controller.pause()
            self._stale = True
            return
        self._stale = False
        right = self.merger.positions(RIGHT_ARM)
        if self._band is not None and time.monotonic() - self._band_s > self._band_timeout_s:
            self.get_logger().warning(
                f'band polygon older than band_timeout_s {self._band_timeout_s:g} s: the GLI '
                'feedback comes from the belief until a new one comes')
            self._band = None
        gli = self.controller.measure_gli(self._band, right)
        c = self.controller
        restarts, pushes, lags = c.restarts_, c.pushes_, c.lag_restarts_
        command = c.tick(right, self.merger.velocities(RIGHT_ARM), gli)
        if c.lag_restarts_ != lags:
            self.get_logger().warning(
                'the arm is further from the last command than it can lag (moved by hand or '
                'pushed?): the commands start again from the measured pose',
                throttle_duration_sec=1.0)
        if self.controller.pushes_ != pushes:
            self.get_logger().warning(
                'the command has stood still while the belief\'s states expect motion: '
                f'following the policy\'s prediction for {self.controller.config.stall_push_s:g}'
                ' s')
        if self.controller.restarts_ != restarts:
            self.get_logger().warning(
                f'the band\'s GLI {gli:.2f} has stood for another winding count than the '
                f'belief\'s for {self.controller.config.gli_restart_s:g} s: the policy starts '
                'again from the states at the measured count')
        if command is None:
            self.get_logger().warning('joint states cannot be trusted: holding (no commands)',
                                      throttle_duration_sec=1.0)
            return
        self.commands.publish(command, self.get_clock().now().to_msg())
        self._publish_telemetry(right, gli)

    def _publish_telemetry(self, right: np.ndarray, gli: float | None) -> None:
        c = self.controller
        if gli is not None and self._ticks % self._marker_every == 0:
            self._pub_markers.publish(scene_markers(self._band, c.object_polyline(right),
                                                    self.get_clock().now().to_msg()))
        self._ticks += 1
        self._pub_step.publish(Int32(data=int(c.t)))
        self._pub_cost.publish(Float64(data=c.cost_to_go()))
        self._pub_gli.publish(Float64(data=float(gli if gli is not None else c.expected_gli())))
        self._pub_gli_source.publish(String(data='band' if gli is not None else 'belief'))
        if self.merger.has(LEFT_ARM):
            self._pub_hand.publish(Float64(data=c.kin.hand_distance(
                right, self.merger.positions(LEFT_ARM))))


def main(args=None) -> int:
    return run(Planner, args,
               help_text=node_help('planner', __doc__))


if __name__ == '__main__':
    raise SystemExit(main())
