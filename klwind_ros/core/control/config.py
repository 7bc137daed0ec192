"""The planner's settings: one dataclass, the single source of their defaults and ranges.

The planner node declares its ROS parameters from :func:`parameter_specs`, the core closed
loop, the benches and the main job build from :class:`PlannerConfig`, and a test checks that
``config/planner.yaml`` agrees with it. Every value is checked on construction, so a value
that reaches the controller (at start or changed at run time) is of the right type and in
range: integers are accepted for float settings (``-p w_ref:=2`` arrives as an integer), and
an integer outside a float range is refused like any other value.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

#: The model rate the tick defaults are meant for, Hz (the trainer's default).
DEFAULT_RATE_HZ = 100.0
#: Settings counted in ticks at the model rate.
TICK_SETTINGS = ('horizon', 'settle_ticks', 'lookahead')


def _setting(default, description: str, lo=None, hi=None):
    return field(default=default, metadata={'description': description, 'range': (lo, hi)})


@dataclass(frozen=True)
class PlannerConfig:
    """Targets, costs and safety settings of the planner (see ``config/planner.yaml``)."""

    w_ref: float = _setting(2.9, 'Target GLI at the end of the horizon (with windings 0).',
                            -100.0, 100.0)
    windings: int = _setting(0, "Windings to reach (1 or 2): w_ref is then the model's "
                             'measured level; 0 uses w_ref.', 0, 2)
    H_ref: float = _setting(0.35, 'Target hand distance, m.', 0.0, 2.0)
    horizon: int = _setting(1000, 'Horizon T, ticks at the model rate (100 Hz: 10 s; a 1 kHz '
                            'model needs 10000 for the same 10 s).', 1, 100000)
    weight_hand: float = _setting(50.0, 'Running cost weight on (H_ref - H)^2, per m^2.',
                                  0.0, 1e6)
    weight_gli: float = _setting(2000.0, 'Terminal cost weight on (w_ref - w)^2.', 0.0, 1e6)
    weight_gli_running: float = _setting(0.0, 'Running cost weight on (w_ref - w)^2 per tick '
                                         "(0: the paper's problem, the GLI only at the end).",
                                         0.0, 1e6)
    settle_ticks: int = _setting(150, 'Reach w_ref this many ticks before the end of the '
                                 "horizon and hold it (0: the paper's problem).", 0, 100000)
    lookahead: int = _setting(15, 'Command the expected pose this many ticks ahead.', 1, 1000)
    gli_feedback: bool = _setting(True, 'Filter the belief with the measured GLI of the band '
                                  'polygon (false: joints only).')
    gli_sigma: float = _setting(0.1, 'Trust in the measured GLI (std of its likelihood).',
                                1e-3, 100.0)
    gli_restart_s: float = _setting(0.0, 'When the measured GLI has stood for another winding '
                                    "count than the belief's for this long, s, start the "
                                    'policy again from the states at the measured count (a '
                                    'band that came unwound is wound again; 0: never; needs '
                                    'gli_feedback).', 0.0, 60.0)
    filter_sd_rad: float = _setting(0.05, 'Measurement spread added to the states\' joint '
                                    'position spread in the belief filter, rad.', 0.0, 1.0)
    hand_shift_max_m: float = _setting(0.05, 'Largest shift of the demonstrated poses along '
                                       'the hand axis toward H_ref, m (0: none, the paper\'s '
                                       'command rule: the hand ends where a demonstration '
                                       'did).', 0.0, 0.2)
    hand_shift_when_wound: bool = _setting(False, 'Shift only by the belief\'s mass on states '
                                           'at the target\'s winding count (false: from the '
                                           'start).')
    stall_push_s: float = _setting(0.5, 'When the command has stood still for 0.2 s while the '
                                   "belief's states expect motion (a fixed point of the "
                                   'command rule), follow the policy\'s own prediction for '
                                   'this long, s, the joints left out of the filter (0: '
                                   'never).', 0.0, 10.0)
    command_by_precision: bool = _setting(True, 'Weigh each predicted state\'s joint '
                                          'positions in the command by its mass over its '
                                          'position variance (false: by its mass, the '
                                          "expected pose, the paper's rule).")
    observe_velocities: bool = _setting(False, 'Filter the belief with the joint velocities '
                                        'too (default: positions only).')
    velocity_scale: float = _setting(0.5, 'Fraction of the URDF velocity limits commands may '
                                     'use.', 1e-3, 1.0)
    control_rate_hz: float = _setting(0.0, 'Control ticks per second (0: the model rate). The '
                                      'model rate must be a whole multiple: each tick then '
                                      'advances the policy by that many model ticks.',
                                      0.0, 10000.0)
    stale_timeout_s: float = _setting(0.2, 'No command while joint states are older than '
                                      'this, s.', 1e-3, 10.0)
    servo_lag_s: float = _setting(0.15, 'How long the arm may lag its commands, s (servo '
                                  'time constant + joint-state delay + a tick): a measured '
                                  'pose further than velocity_scale x velocity limit x this + '
                                  'servo_lag_margin_rad from the last command starts the '
                                  'commands again from the measured pose.', 0.01, 2.0)
    servo_lag_margin_rad: float = _setting(0.05, "Sensor noise and the arm's steady tracking "
                                           'error allowed on top of servo_lag_s, rad (keep it '
                                           'above the steady error, or the commands sag with '
                                           'the arm).', 0.005, 0.5)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            kind = type(f.default)
            if kind is bool:
                if not isinstance(value, bool):
                    raise ValueError(f'parameter {f.name}: expected true or false, got '
                                     f'{value!r}')
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'parameter {f.name}: expected a number, got {value!r}')
            if kind is int and not isinstance(value, int):
                raise ValueError(f'parameter {f.name}: expected an integer, got {value!r}')
            if kind is float:
                value = float(value)
                object.__setattr__(self, f.name, value)
            lo, hi = f.metadata['range']
            if not math.isfinite(value) or not lo <= value <= hi:
                raise ValueError(f'parameter {f.name}: {value!r} is outside [{lo}, {hi}]')

    def scaled_to(self, rate_hz: float, from_hz: float = DEFAULT_RATE_HZ) -> 'PlannerConfig':
        """A copy whose tick settings (horizon, settle_ticks, lookahead) last as long in
        seconds at ``rate_hz`` as these do at ``from_hz`` (the defaults are meant for a
        100 Hz model: a 10 s horizon; a 1 kHz model needs 10000 ticks for the same)."""
        factor = float(rate_hz) / float(from_hz)
        if not math.isfinite(factor) or factor <= 0:
            raise ValueError(f'rate {rate_hz!r} Hz: expected a positive rate')
        if factor == 1.0:
            return self
        return self.replace(**{name: max(int(round(getattr(self, name) * factor)), 1 if
                                         name != 'settle_ticks' else 0)
                               for name in TICK_SETTINGS})

    def seconds(self, rate_hz: float) -> float:
        """The horizon in seconds at ``rate_hz``."""
        return self.horizon / float(rate_hz)

    def replace(self, **changes) -> 'PlannerConfig':
        """A copy with ``changes``, checked; ValueError names the first bad one."""
        unknown = sorted(set(changes) - set(names()))
        if unknown:
            raise ValueError(f'parameter {unknown[0]}: not a planner setting')
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class ParameterSpec:
    """One setting as a ROS parameter: name, default, description, range (or None)."""

    name: str
    default: object
    description: str
    range: tuple | None


def parameter_specs() -> list[ParameterSpec]:
    """The settings of :class:`PlannerConfig`, in declaration order."""
    out = []
    for f in dataclasses.fields(PlannerConfig):
        lo, hi = f.metadata['range']
        out.append(ParameterSpec(f.name, f.default, f.metadata['description'],
                                 None if lo is None else (lo, hi)))
    return out


def names() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(PlannerConfig))
