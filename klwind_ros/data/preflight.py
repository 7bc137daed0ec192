"""The preflight's checks, without ROS: what was heard on the robot's topics against what the
planner needs (issue 37, item 3).

The node (:mod:`klwind_ros.preflight`) listens for a few seconds and hands what it heard to
:func:`run_checks`: one :class:`Check` per row of the table it prints. Each check names what it
measured and what it wants, so a failed row says what to fix.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ..core.band.scene import SceneGeometry, scene_from_dict
from ..core.robot.joints import LEFT_ARM, RIGHT_ARM
from .band_series import STAMP_TOLERANCE_NS


class Verdict(str, enum.Enum):
    PASS = 'pass'
    FAIL = 'FAIL'
    SKIP = 'skipped'


@dataclass(frozen=True)
class Check:
    """One row: what was checked, what was measured, what is wanted, the verdict."""

    name: str
    measured: str
    wanted: str
    verdict: Verdict


@dataclass
class Heard:
    """What the node heard in its window (times in ns, ROS time of this host)."""

    joint_receive_ns: list = field(default_factory=list)     # per message with the right arm
    joint_stamp_ns: list = field(default_factory=list)       # their header stamps
    joint_names: set = field(default_factory=set)            # every name heard
    positions: dict = field(default_factory=dict)            # name -> last position, rad
    joint_publishers: list = field(default_factory=list)     # (node, reliability, durability)
    command_subscribers: list = field(default_factory=list)  # (node, type, reliability,
    #                                                          durability)
    band_receive_ns: list = field(default_factory=list)
    band_stamp_ns: list = field(default_factory=list)
    band_frames: set = field(default_factory=set)


@dataclass(frozen=True)
class Wanted:
    """The planner's needs and the preflight's tolerances."""

    command_type: str                       # e.g. 'sensor_msgs/msg/JointState'
    start_states: np.ndarray                # (S, 7) the model's start states' joint means
    left_hold: np.ndarray                   # (7,) the left arm's pose the controller assumes
    model_scene: dict                       # the model header's scene
    scene: SceneGeometry                    # the scene file's
    min_joint_rate_hz: float = 50.0
    start_tolerance_rad: float = 0.15
    left_tolerance_rad: float = 0.05
    band: bool = True                       # False: no band sensor (no GLI feedback)
    min_band_rate_hz: float = 10.0
    band_frame_id: str = 'base'


#: the share of band polygons whose stamp must lie within STAMP_TOLERANCE_NS of a joint state
MIN_PAIRED = 0.9
#: a joint state may arrive this long after the band polygon made from it (two topics, no
#: order between them), ns
PAIRING_SLACK_NS = 100_000_000


def _stamp_offsets_ns(heard: Heard) -> tuple[np.ndarray, int]:
    """Per band polygon, abs(its stamp - the nearest stamp of the joint states heard by the
    time it came, or within PAIRING_SLACK_NS after), ns; and how many polygons came before
    any joint state (discovery may match the band's subscription first: such a polygon's
    joint state was sent but not heard, so it cannot be judged). Only what had been heard
    counts, so a band clock running ahead shows as well as one running behind."""
    j_recv = np.asarray(heard.joint_receive_ns, dtype=np.int64)
    j_stamp = np.asarray(heard.joint_stamp_ns, dtype=np.int64)
    offsets, unjudged = [], 0
    for recv, stamp in zip(heard.band_receive_ns, heard.band_stamp_ns):
        known = j_stamp[j_recv <= recv + PAIRING_SLACK_NS]
        if not len(known):
            unjudged += 1
            continue
        offsets.append(int(np.abs(known - stamp).min()))
    return np.asarray(offsets, dtype=np.int64), unjudged


def _rate_hz(receive_ns: list) -> float:
    t = np.asarray(receive_ns, dtype=float) * 1e-9
    return float((len(t) - 1) / (t[-1] - t[0])) if len(t) > 1 and t[-1] > t[0] else 0.0


def _row(name: str, measured: str, wanted: str, ok: bool) -> Check:
    return Check(name, measured, wanted, Verdict.PASS if ok else Verdict.FAIL)


def _pose(positions: dict, names) -> np.ndarray | None:
    if not all(n in positions for n in names):
        return None
    q = np.array([positions[n] for n in names], dtype=float)
    return q if np.all(np.isfinite(q)) else None


def scene_differences(model_scene: dict, scene: SceneGeometry, tol: float = 1e-9) -> list[str]:
    """The scene keys whose values differ between a model's header and a scene file."""
    theirs = scene_from_dict(model_scene).to_dict()
    ours = scene.to_dict()
    out = []
    for key in sorted(set(theirs) | set(ours)):
        a, b = theirs.get(key), ours.get(key)
        try:
            same = np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                               rtol=0.0, atol=tol)
        except (TypeError, ValueError):
            same = a == b
        if not same:
            out.append(key)
    return out


def run_checks(heard: Heard, wanted: Wanted) -> list[Check]:
    """Every check, in the table's order."""
    rows = []
    rate = _rate_hz(heard.joint_receive_ns)
    rows.append(_row('joint states: rate', f'{rate:.1f} Hz ({len(heard.joint_receive_ns)} '
                     'with the right arm)', f'>= {wanted.min_joint_rate_hz:g} Hz',
                     rate >= wanted.min_joint_rate_hz))
    missing = [n for n in RIGHT_ARM + LEFT_ARM if n not in heard.joint_names]
    rows.append(_row('joint states: names',
                     'all 14 arm joints' if not missing else f'missing {", ".join(missing)}',
                     'right_s0 .. left_w2', not missing and bool(heard.joint_receive_ns)))
    pubs = heard.joint_publishers
    rows.append(_row('joint states: publishers and QoS',
                     '; '.join(f'{n} ({r}, {d})' for n, r, d in pubs) or 'none',
                     'one publisher (the planner listens best-effort: any reliability)',
                     len(pubs) == 1))
    subs = heard.command_subscribers
    typed = [s for s in subs if s[1] == wanted.command_type]
    # the planner publishes reliable and volatile: a transient-local subscriber hears nothing
    usable = [s for s in typed if s[3] != 'transient_local']
    rows.append(_row('command topic: subscriber and QoS',
                     '; '.join(f'{n} ({t}, {r}, {d})' for n, t, r, d in subs) or 'none',
                     f'a subscriber of {wanted.command_type}, volatile', bool(usable)))
    right = _pose(heard.positions, RIGHT_ARM)
    if right is None:
        rows.append(_row('right arm near the start', 'no right-arm positions', 'measured', False))
    else:
        d = np.abs(wanted.start_states - right).max(axis=1)
        k = int(np.argmin(d))
        rows.append(_row('right arm near the start', f'{d[k]:.3f} rad (largest joint error to '
                         'the nearest start state of the model)',
                         f'<= {wanted.start_tolerance_rad:g} rad',
                         d[k] <= wanted.start_tolerance_rad))
    left = _pose(heard.positions, LEFT_ARM)
    if left is None:
        rows.append(_row('left arm at left_hold', 'no left-arm positions', 'measured', False))
    else:
        d = float(np.abs(left - wanted.left_hold).max())
        rows.append(_row('left arm at left_hold', f'{d:.3f} rad (largest joint error)',
                         f'<= {wanted.left_tolerance_rad:g} rad (config/poses.yaml)',
                         d <= wanted.left_tolerance_rad))
    if not wanted.band:
        rows.append(Check('band: rate', 'not checked (band: false)', 'the planner then has '
                          'no GLI feedback', Verdict.SKIP))
    else:
        rate = _rate_hz(heard.band_receive_ns)
        rows.append(_row('band: rate', f'{rate:.1f} Hz ({len(heard.band_receive_ns)} '
                         'polygons)', f'>= {wanted.min_band_rate_hz:g} Hz',
                         rate >= wanted.min_band_rate_hz))
        offset, unjudged = _stamp_offsets_ns(heard)
        if len(offset):
            # a best-effort subscriber may miss the odd joint state (its polygon then pairs
            # with a neighbour, a period away): the stamps are judged on nearly all polygons
            share = float(np.mean(offset <= STAMP_TOLERANCE_NS))
            rows.append(_row('band: stamps against the joint states',
                             f'{100 * share:.0f}% of {len(offset)} polygons within; nearest '
                             f'joint state {np.median(offset) * 1e-6:.2f} ms (median), '
                             f'{float(offset.max()) * 1e-6:.2f} ms (worst)'
                             + (f'; {unjudged} heard before any joint state, not judged'
                                if unjudged else ''),
                             f'<= {STAMP_TOLERANCE_NS * 1e-6:g} ms for {100 * MIN_PAIRED:.0f}%',
                             share >= MIN_PAIRED))
        else:
            rows.append(_row('band: stamps against the joint states', 'nothing to compare',
                             'polygons and joint states', False))
        frames = sorted(heard.band_frames)
        rows.append(_row('band: frame', ', '.join(frames) or 'none',
                         repr(wanted.band_frame_id), frames == [wanted.band_frame_id]))
    try:
        diff = scene_differences(wanted.model_scene, wanted.scene)
        measured = 'the same' if not diff else f'differ in {", ".join(diff)}'
    except ValueError as exc:
        diff, measured = ['?'], f'the model\'s scene cannot be read ({exc})'
    rows.append(_row("model's scene against the scene file", measured, 'the same', not diff))
    return rows


def table(rows: list[Check]) -> str:
    """The rows as a Markdown table."""
    lines = ['| check | measured | wanted | result |', '|---|---|---|---|']
    lines += [f'| {r.name} | {r.measured} | {r.wanted} | {r.verdict.value} |' for r in rows]
    return '\n'.join(lines)


def start_states(model, min_prob: float = 1e-3) -> np.ndarray:
    """(S, 7) joint means of the model's states that a demonstration starts in (start
    probability at least ``min_prob``; the most probable one if none is)."""
    p = np.asarray(model.hmm.startprob_, dtype=float)
    keep = np.flatnonzero(p >= min_prob)
    if not len(keep):
        keep = np.array([int(np.argmax(p))])
    return np.asarray(model.hmm.means_, dtype=float)[keep, :len(RIGHT_ARM)]
