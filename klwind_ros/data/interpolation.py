"""Demonstrations interpolated between neighbouring ones: states between the branches.

The planner's hand distance is a staircase over H_ref: each run ends at the hand distance of
one demonstration (docs/findings.md, blends), because the model has no states between
the branches. Here each pair of demonstrations that are neighbours in winding hand distance
gives blends: the two joint trajectories are aligned in time at the same landmarks (the start
of the approach; each turn's start and end, where the GLI leaves a level and reaches the next)
and mixed, q = (1 - f) q_a + f q_b. A blend is a motion the demonstrations did not show, so it
is not trusted: it is replayed through the winding world, which gives its GLI and hand
distance (what the model learns), and a blend with an event or that does not end wound
twice is dropped. Only the kinematic world is used for that check.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.band.scene import SceneGeometry
from ..core.robot.kinematics import BaxterKinematics
from ..core.band.winding import wind
from .training_data import Demo

#: GLI margin that marks a turn leaving one level and reaching the next.
LEVEL_MARGIN = 0.05
#: A blend must end within this of the double-winding level.
END_TOLERANCE = 0.1
#: Where a demonstration wound: its hand distance over this last stretch, s.
END_WINDOW_S = 3.0


@dataclass
class Blend:
    """One blend and what the winding world made of it."""

    name: str
    demo: Demo | None           # None: dropped
    end_hand_m: float
    end_gli: float
    events: int


def landmarks(demo: Demo, levels: dict) -> np.ndarray:
    """Times (s) at which ``demo`` starts, leaves its start pose (5 mm of hand distance),
    starts and ends each turn (its GLI crossing the levels by LEVEL_MARGIN), and ends."""
    t, g, h = demo.t_s, demo.gli, demo.hand_distance_m

    def first(mask):
        if not mask.any():
            raise ValueError(f'{demo.path}: its GLI does not pass the winding levels')
        return t[int(np.argmax(mask))]
    m = LEVEL_MARGIN
    marks = [0.0, first(np.abs(h - h[0]) > 0.005),
             first(g > levels['hooked'] + m), first(g > levels['single'] - m),
             first(g > levels['single'] + m), first(g > levels['double'] - m), t[-1]]
    return np.maximum.accumulate(np.asarray(marks))


def end_hand_distance(demo: Demo, seconds: float = END_WINDOW_S) -> float:
    """Median hand distance of the last ``seconds``, m: where the demonstration wound."""
    return float(np.median(demo.hand_distance_m[demo.t_s > demo.t_s[-1] - seconds]))


def interpolate(demos: list[Demo], per_pair: int, levels: dict, geom: SceneGeometry,
                kin: BaxterKinematics, left: np.ndarray) -> list[Blend]:
    """``per_pair`` blends (fractions k / (per_pair + 1)) of each pair of demonstrations
    that are neighbours in their winding hand distance; the left arm held at ``left``."""
    if per_pair < 1:
        return []
    order = sorted(range(len(demos)), key=lambda i: end_hand_distance(demos[i]))
    out = []
    for a, b in zip(order[:-1], order[1:]):
        da, db = demos[a], demos[b]
        tb = np.interp(da.t_s, landmarks(da, levels), landmarks(db, levels))
        qb = np.column_stack([np.interp(tb, db.t_s, db.position[:, j]) for j in range(7)])
        for k in range(1, per_pair + 1):
            f = k / (per_pair + 1)
            q = (1 - f) * da.position + f * qb
            _, gli, hand, events = wind(q, left, geom, kin)
            events = len(events)
            name = f'interpolated:{Path(da.path).name}+{Path(db.path).name}@{f:.2f}'
            ok = events == 0 and abs(gli[-1] - levels['double']) <= END_TOLERANCE
            demo = (Demo(Path(name), '', da.t_s, q, np.gradient(q, da.t_s, axis=0), hand, gli,
                         'differences') if ok else None)
            end = float(np.median(hand[da.t_s > da.t_s[-1] - END_WINDOW_S]))
            out.append(Blend(name, demo, end, float(gli[-1]), events))
    return out
