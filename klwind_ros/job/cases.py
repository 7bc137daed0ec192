"""One closed-loop case of the main job: what was asked, what the system did, the verdict."""
from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import topics
from ..core.control.controller import windings_at
from ..data import bagio
from ..data.band_series import BandSeries, read_band_series

#: The targets of a case (issue 6): the intended winding count, these, no command outside
#: the URDF limits.
TARGETS = {'gli_error': 0.15, 'hand_rmse_m': 0.03}
WORLD_TOPICS = tuple(topics.absolute(t) for t in (topics.GLI, topics.HAND_DISTANCE,
                                                  topics.EVENTS))
TENSION_TOPIC = topics.absolute(topics.TENSION)
STEP_TOPIC = topics.absolute(topics.PLANNER_STEP)
#: Events reported but not a miss: the band sliding along the object (the physics world's
#: ``slip``) is not one of the paper's compatibility events (slack, contact loss, falling
#: off), and it is how the plunge brings the band down to the collar: every physics
#: demonstration has it.
TOLERATED_EVENTS = ('slip',)


def parse_case(text: str) -> tuple[int, float]:
    """'windings:H_ref_m' -> (windings, H_ref); ValueError naming the text otherwise."""
    try:
        windings, hand_ref = text.split(':')
        windings, hand_ref = int(windings), float(hand_ref)
    except ValueError:
        raise ValueError(f'case {text!r}: expected windings:H_ref_m, e.g. 2:0.35') from None
    if windings not in (1, 2) or not 0.0 < hand_ref < 2.0:
        raise ValueError(f'case {text!r}: windings must be 1 or 2 and H_ref in (0, 2) m')
    return windings, hand_ref


@dataclass
class CaseSeries:
    """The case over time (s from the planner's first command), for the figures."""

    t_s: np.ndarray
    gli: np.ndarray
    hand_t_s: np.ndarray
    hand_m: np.ndarray
    band: np.ndarray                 # (n, 3) the last band polygon
    right_end: np.ndarray            # (7,) right arm at that polygon
    left_end: np.ndarray             # (7,)
    tension_t_s: np.ndarray | None = None    # where the world models tension
    tension_n: np.ndarray | None = None


@dataclass
class CaseResult:
    """What one case asked for and what the system did."""

    name: str
    condition: str
    windings_wanted: int
    hand_ref_m: float
    w_ref: float
    windings_reached: int
    gli_final: float
    gli_error: float
    hand_rmse_m: float
    events: int
    commands: int
    clamped: int
    outside_limits: int
    short: list = field(default_factory=list)      # the targets missed, in words
    tension_final_n: float | None = None           # where the world models tension
    # during the winding: from the first command until the GLI first comes within 0.15 of
    # its final value (the force H_ref sets while the band wraps; the paper's Fig. 8)
    tension_winding_median_n: float | None = None
    tension_winding_max_n: float | None = None
    measured_by: str = 'world'                     # Source: the world's topics or the band
    event_names: list = field(default_factory=list)  # the world's events, in order
    # with the band estimator's feedback: the share of its polygons whose GLI is within 0.15
    # of the world band's of the same joint state, and of the joint states it published for
    estimator_within: float | None = None
    estimator_published: float | None = None
    series: CaseSeries | None = field(default=None, repr=False)

    @property
    def meets_targets(self) -> bool:
        return not self.short

    @property
    def verdict(self) -> str:
        return 'meets the targets' if not self.short else 'short: ' + ', '.join(self.short)

    def to_dict(self) -> dict:
        """The scalars, for results.json."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
             if f.name != 'series'}
        d.update(meets_targets=self.meets_targets, verdict=self.verdict)
        return {k: None if isinstance(v, float) and v != v else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict) -> 'CaseResult':
        """The case back from :meth:`to_dict` (without its series): the docs' tables are
        rendered from results.json (:mod:`.results_doc`). Missing numbers (None) are NaN."""
        names = {f.name for f in dataclasses.fields(cls)} - {'series'}
        unknown = set(d) - names - {'meets_targets', 'verdict'}
        if unknown:
            raise ValueError(f'a case record with unknown keys: {", ".join(sorted(unknown))}')
        floats = ('w_ref', 'gli_final', 'gli_error', 'hand_rmse_m')
        return cls(**{k: float('nan') if k in floats and d[k] is None else d[k]
                      for k in names if k in d})


def refused_case(name: str, condition: str, windings: int, hand_ref: float,
                 reason: str) -> CaseResult:
    """A case the planner was not run on (it would refuse it): a miss, with the reason."""
    nan = float('nan')
    return CaseResult(name=name, condition=condition, windings_wanted=windings,
                      hand_ref_m=hand_ref, w_ref=nan, windings_reached=0, gli_final=nan,
                      gli_error=nan, hand_rmse_m=nan, events=0, commands=0, clamped=0,
                      outside_limits=0, short=[reason])


def estimator_agreement(bag: Path, topic: str, geom, kin,
                        world: BandSeries | None = None) -> tuple[float, float]:
    """The band estimator's polygons on ``topic`` in ``bag`` against the world's band
    (``world``: its series as :func:`evaluate_case` read it; None: read here): the share
    whose GLI is within 0.15 of the world polygon's of the same joint state (stamp), and the
    share of the world's polygons it published one for (none while pointing)."""
    if world is None:
        world = read_band_series(bag, geom, kin, skip_unpaired=True)
    est = read_band_series(bag, geom, kin, skip_unpaired=True, joints=world.joints,
                           topic=topic)
    index = {int(s): k for k, s in enumerate(world.stamp_ns)}
    pairs = [(index[int(s)], k) for k, s in enumerate(est.stamp_ns) if int(s) in index]
    if not pairs:
        raise RuntimeError(f'{bag}: no estimator polygon shares a stamp with the world\'s')
    w, e = np.array(pairs).T
    return (float(np.mean(np.abs(est.gli[e] - world.gli[w]) <= TARGETS['gli_error'])),
            len(pairs) / len(world.stamp_ns))


class Source(str, enum.Enum):
    """Where a case's GLI, hand distance and events come from."""

    AUTO = 'auto'            # the world's topics where the bag has them, else the band
    WORLD = 'world'          # the simulated world's own klwind/gli, hand_distance, events
    BAND = 'band'            # the recorded band polygons and joint states (a real robot's)


def evaluate_case(bag: Path, name: str, condition: str, windings: int, hand_ref: float,
                  model, velocity_scale: float, geom, kin, source: Source = Source.AUTO,
                  series: BandSeries | None = None) -> CaseResult:
    """The measures of one case, from its bag, from the planner's first command.

    With ``source`` WORLD (AUTO where the bag has them) the world's own topics: the recorded
    joint states carry the sensor noise of the noise row, and a GLI recomputed from them
    would too. With BAND (AUTO without them: a real run) the GLI of each recorded band
    polygon and the hand distance of the joint state paired with it; no events then
    (nothing on a real robot reports slack or contact loss). ``series``: the bag's band
    series if the caller has read it already."""
    levels = model.levels
    w_ref = levels['single' if windings == 1 else 'double']
    commands = list(bagio.iter_messages(bag, [topics.RIGHT_JOINT_COMMAND]))
    if not commands:
        raise RuntimeError(f'{bag}: the planner published no command')
    # The planner's tick 0: from its step counter (it publishes t + 1 after the command of
    # tick t), since the recorder may match the command topic a few messages late.
    rate_hz = float(model.header['rate_hz'])
    steps = list(bagio.iter_messages(bag, [STEP_TOPIC]))
    first = commands[0].log_time_ns
    if steps:
        first = min(first, min(s.log_time_ns - int((s.msg.data - 1) * 1e9 / rate_hz)
                               for s in steps[:50]))
    if series is None:
        series = read_band_series(bag, geom, kin, skip_unpaired=True)
    source = Source(source)
    recorded = bagio.summarize(bag)['topics']
    if source is Source.AUTO:
        source = Source.WORLD if all(t in recorded for t in WORLD_TOPICS[:2]) else Source.BAND
    gli_topic, hand_topic, events_topic = WORLD_TOPICS
    if source is Source.WORLD:
        truth = {topic: [m for m in bagio.iter_messages(bag, [topic])
                         if m.log_time_ns >= first] for topic in WORLD_TOPICS}
        if not (truth[gli_topic] and truth[hand_topic]):
            raise RuntimeError(f'{bag}: the world published no GLI or hand distance')
        gli = np.array([m.msg.data for m in truth[gli_topic]])
        t_s = np.array([m.log_time_ns for m in truth[gli_topic]]) * 1e-9
        hand = np.array([m.msg.data for m in truth[hand_topic]])
        hand_t_s = np.array([m.log_time_ns for m in truth[hand_topic]]) * 1e-9
    else:
        # from the first command on the recorder's clock (``first`` is a log time): the
        # polygons of the joint states logged since, not those stamped since (a stamp is the
        # robot's clock, behind the log by the transport delay, or by any offset between the
        # robot's clock and the recorder's); their time axis stays the stamps
        keep = series.joints.log_time_ns[series.joint_rows] >= first
        if not np.any(keep):
            raise RuntimeError(f'{bag}: no band polygon after the planner\'s first command')
        gli, hand = series.gli[keep], series.hand_distance_m[keep]
        t_s = hand_t_s = series.stamp_ns[keep] * 1e-9
        truth = {events_topic: []}
    cmd = np.array([c.msg.position for c in commands])
    limits = kin.arm_limits('right')
    step = limits.velocity * velocity_scale / rate_hz
    clamped = int(np.any(np.abs(np.diff(cmd, axis=0)) >= step * (1 - 1e-6), axis=1).sum())
    reached = windings_at(gli[-1], levels)
    rmse = float(np.sqrt(np.mean((hand - hand_ref) ** 2)))
    outside = int((~limits.contains(cmd)).sum())
    short = [f'{reached} windings'] if reached != windings else []
    if abs(gli[-1] - w_ref) > TARGETS['gli_error']:
        short.append(f'|w_T - w_ref| {abs(gli[-1] - w_ref):.3f}')
    if rmse > TARGETS['hand_rmse_m']:
        short.append(f'RMSE {100 * rmse:.1f} cm')
    if outside:
        short.append('commands outside the limits')
    breaking = [m.msg.data for m in truth[events_topic]
                if m.msg.data not in TOLERATED_EVENTS]
    if breaking:
        short.append(f'{len(breaking)} events')
    tension_msgs = [m for m in bagio.iter_messages(bag, [TENSION_TOPIC])
                    if m.log_time_ns >= first]
    tension = np.array([m.msg.data for m in tension_msgs])
    tension_t_s = np.array([m.log_time_ns for m in tension_msgs]) * 1e-9
    during = winding_tension(t_s, gli, tension_t_s, tension)
    row = series.joint_rows[-1]
    q = series.joints.position[row]
    return CaseResult(
        name=name, condition=condition, windings_wanted=windings, hand_ref_m=hand_ref,
        w_ref=float(w_ref), windings_reached=reached, gli_final=float(gli[-1]),
        gli_error=float(abs(gli[-1] - w_ref)), hand_rmse_m=rmse,
        events=len(truth[events_topic]), commands=len(cmd), clamped=clamped,
        outside_limits=outside, short=short,
        tension_final_n=float(tension[-1]) if len(tension) else None,
        tension_winding_median_n=during[0], tension_winding_max_n=during[1],
        measured_by=source.value,
        event_names=[m.msg.data for m in truth[events_topic]],
        series=CaseSeries(t_s - t_s[0], gli, hand_t_s - t_s[0], hand, series.bands[-1],
                          q[:7], q[7:], tension_t_s - t_s[0] if len(tension) else None,
                          tension if len(tension) else None))


def winding_tension(t_s: np.ndarray, gli: np.ndarray, tension_t_s: np.ndarray,
                    tension_n: np.ndarray) -> tuple[float | None, float | None]:
    """The band tension's median and maximum during the winding: the samples up to the
    first GLI sample within ``TARGETS['gli_error']`` of the last one; the whole run where
    the GLI ends within half a winding of where it began (a run that did not wind is one
    long attempt). (None, None) without tension samples."""
    if len(tension_n) == 0:
        return None, None
    end = t_s[-1]
    if abs(gli[-1] - gli[0]) >= 0.5:
        end = t_s[np.flatnonzero(np.abs(gli - gli[-1]) <= TARGETS['gli_error'])[0]]
    during = tension_n[tension_t_s <= end]
    if len(during) == 0:                  # wound before the first tension sample
        during = tension_n[:1]
    return float(np.median(during)), float(np.max(during))
