"""The closed loop of planner and mock Baxter in one process, without ROS.

The same objects as the nodes: the planner's :class:`Controller`, the mock's
:class:`SimulatedArm` and a band world (:func:`make_world`). Each control tick (at the model
rate) the arm reports its joints (with its sensor noise), the controller measures the GLI of
the world's band polygon at the reported pose and commands; the arm follows for the tick in
1 ms steps; the world updates the band. This is what the nodes do over DDS, minus the
transport's timing, so it answers "what would this model do" in seconds, deterministically.

With ``feedback`` :attr:`Feedback.ESTIMATOR` the controller's GLI feedback comes from the band
estimator instead (:mod:`.band.estimator`, the ``band_estimator`` node's core), fed the
reported joints as the node is: the world's band is then never shown to the controller and
only decides the outcome, as on a real Baxter.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ..files import load_poses
from .band.world import BandWorld, WorldKind, advance, make_world
from .control.baselines import make_controller
from .control.config import PlannerConfig
from .control.controller import Controller, windings_at
from .robot.arm import Disturbance, SimulatedArm
from .robot.joints import RIGHT_ARM

ARM_STEP_S = 0.001


class Feedback(str, enum.Enum):
    """Where the controller's GLI feedback comes from."""

    WORLD = 'world'            # the world's band (mock_baxter's klwind/band)
    ESTIMATOR = 'estimator'    # the band estimator on the reported joints


@dataclass
class Run:
    """One closed-loop run, sampled each control tick.

    t_s (N,) time after the tick, s; gli (N,), hand_m (N,), tension_n (N,; NaN where the
    world has no tension) of the world; right (N, 7) true
    positions after the tick; measured (N, 7) and velocity (N, 7) what the controller was
    given; measured_gli (N,) the GLI it was given (NaN: none); commands (N, 7) (NaN rows:
    no command); events list of (tick, event); clamped: commands the limiter changed;
    compression_m (N,) the object's radial compression (NaN where it has no soft section).
    """

    t_s: np.ndarray
    gli: np.ndarray
    hand_m: np.ndarray
    tension_n: np.ndarray
    right: np.ndarray
    measured: np.ndarray
    velocity: np.ndarray
    measured_gli: np.ndarray
    commands: np.ndarray
    events: list = field(default_factory=list)
    clamped: int = 0
    compression_m: np.ndarray | None = None

    def windings(self, levels: dict) -> int:
        """Windings reached at the end (see :func:`windings_at`)."""
        return windings_at(self.gli[-1], levels)

    def hand_rmse_m(self, hand_ref_m: float) -> float:
        return float(np.sqrt(np.mean((self.hand_m - hand_ref_m) ** 2)))

    def approach_tick(self, hand_ref_m: float, within_m: float = 0.01) -> int | None:
        """The first tick the hand is within ``within_m`` of ``hand_ref_m`` (None: never):
        where the approach ends (issue 11's reading of the RMSE target)."""
        near = np.flatnonzero(np.abs(np.asarray(self.hand_m) - hand_ref_m) <= within_m)
        return int(near[0]) if len(near) else None

    def hand_rmse_after_approach_m(self, hand_ref_m: float) -> float | None:
        """The hand-distance RMSE from :meth:`approach_tick` on (None: never there)."""
        k = self.approach_tick(hand_ref_m)
        if k is None:
            return None
        return float(np.sqrt(np.mean((np.asarray(self.hand_m[k:]) - hand_ref_m) ** 2)))


def simulate(controller: Controller, arm: SimulatedArm, world: BandWorld, left: np.ndarray,
             seconds: float, observer=None, estimator=None) -> Run:
    """Run ``controller`` against ``arm`` and ``world`` for ``seconds``, with the left arm
    held at ``left`` (7,), rad. ``observer(tick, controller, arm)``, if given, is called after
    each command. ``estimator`` (a :class:`~.band.estimator.BandEstimator`), if given, places
    the band the GLI feedback is measured on from the reported joints, in place of the
    world's."""
    kin = controller.kin
    left = np.asarray(left, dtype=float)
    rate = controller.tick_hz
    substeps = max(int(round(1.0 / (rate * ARM_STEP_S))), 1)
    dt = 1.0 / (rate * substeps)
    ticks = int(round(seconds * rate))
    state = advance(world, kin, arm.q, left, 0.0)
    rows = {k: [] for k in ('t', 'gli', 'hand', 'ten', 'comp', 'q', 'meas', 'vel', 'mgli',
                            'cmd')}
    events = [(0, e) for e in state.events]      # the start's own (a start in collision)
    for tick in range(ticks):
        t = tick / rate
        measured, velocity = arm.measure()
        band = state.band
        if estimator is not None:
            # as the node: no band while a plunge's pointing is under way (its shape then is
            # not the placed one), and the controller does without GLI feedback there
            estimate = estimator.update(*kin.frame_poses(('right_gripper', 'left_gripper'),
                                                         right=measured, left=left))
            band = None if estimate.pointing else estimate.band
        gli = controller.measure_gli(band, measured)
        command = controller.tick(measured, velocity, gli)
        if command is not None:
            arm.command(t, RIGHT_ARM, command)
        if observer is not None:
            observer(tick, controller, arm)
        for j in range(substeps):
            arm.advance(t + (j + 1) * dt)
        state = advance(world, kin, arm.q, left, (tick + 1) / rate)
        events += [(tick, e) for e in state.events]
        for key, value in (('t', (tick + 1) / rate), ('gli', state.gli),
                           ('hand', state.hand_distance_m),
                           ('ten', np.nan if state.tension_n is None else state.tension_n),
                           ('comp', np.nan if state.object_compression_m is None
                            else state.object_compression_m),
                           ('q', arm.q.copy()),
                           ('meas', measured), ('vel', velocity),
                           ('mgli', np.nan if gli is None else gli),
                           ('cmd', np.full(7, np.nan) if command is None else command)):
            rows[key].append(value)
    a = {k: np.array(v) for k, v in rows.items()}
    return Run(a['t'], a['gli'], a['hand'], a['ten'], a['q'], a['meas'], a['vel'], a['mgli'],
               a['cmd'], events, controller.limiter.clamped, a['comp'])


def run_model(model, config: PlannerConfig = PlannerConfig(), seconds: float = 13.0,
              world: WorldKind | str = WorldKind.KINEMATIC,
              disturbance: Disturbance = Disturbance(), start_right=None, left=None,
              kin=None, observer=None, band_start: str = 'hooked',
              physics=None, controller: str = 'kl', demos=None,
              tug=None, feedback: Feedback | str = Feedback.WORLD) -> tuple[Run, Controller]:
    """The closed loop with the defaults of the nodes: a controller for ``model`` and
    ``config``, the mock's arm from ``start_right`` (default: the demonstrations' start,
    ``config/poses.yaml``), the left arm at ``left`` (default: holding the tool), and a
    world of the kind given on the model's scene (``band_start``, ``physics``, ``tug``: see
    :func:`make_world`). ``controller``: 'kl' (the planner) or a baseline of
    :mod:`klwind_ros.core.control.baselines` ('replay', 'replay-closed-loop', which need
    ``demos``). ``feedback``: the world's band or the band estimator (physics only: it counts
    the plunge, on the physics world's tool), started from ``band_start``."""
    poses = load_poses()
    start_right = poses['start_right'] if start_right is None else start_right
    left = poses['left_hold'] if left is None else left
    ctrl = make_controller(controller, model, config, kin, demos)
    arm = SimulatedArm(ctrl.limits, start_right, disturbance=disturbance)
    estimator = None
    if Feedback(feedback) == Feedback.ESTIMATOR:
        if physics is None:
            raise ValueError('feedback estimator: it needs the physics world\'s settings (the '
                             'tool it counts on)')
        from .band.estimator import BandEstimator
        from .band.physics import Start
        estimator = BandEstimator(ctrl.geom, physics, wraps=Start(band_start).turns)
    run = simulate(ctrl, arm, make_world(world, ctrl.geom, physics, band_start, tug), left,
                   seconds, observer, estimator)
    return run, ctrl
