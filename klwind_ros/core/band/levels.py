"""The GLI levels of the hooked band, one winding and two: one rule, measured on GLI series.

A demonstration winds twice with a pause after the first winding: its hooked level is the
GLI at the start, its double level the GLI at the end, and its single level the GLI where it
rests (changing slower than ``plateau_rate`` per second) between the two. The levels of a set
are the medians over its demonstrations. A demonstration that winds once (the physics
teacher's: its GLI rises by less than ``ONE_WINDING_RISE``) gives its end as the single level
and no double level; a set of them has none, and a planner on its model refuses two windings.
The trainer stores them in the model; the planner's ``windings`` and the winding count of a
run (:func:`~klwind_ros.core.control.controller.windings_at`) are read against them.
"""
from __future__ import annotations

import numpy as np

PLATEAU_RATE_PER_S = 0.05
EDGE_SAMPLES = 20
#: the levels lie about 1 apart (a winding adds about 1 to the GLI): a smaller rise is one
ONE_WINDING_RISE = 1.5
#: ... and a rise of less than half that spacing is no winding at all (a demonstration that
#: never wound would otherwise give a "one winding" level a hair above the hooked one)
NO_WINDING_RISE = 0.5


def series_levels(t_s: np.ndarray, gli: np.ndarray,
                  plateau_rate: float = PLATEAU_RATE_PER_S) -> dict:
    """Levels of one series: ``hooked``, ``double`` and ``single`` (None where the series
    never rests between its start and its end); a series that winds once gives ``single``
    its end and ``double`` None; one that never winds (its GLI rises by less than
    ``NO_WINDING_RISE``) gives only ``hooked``."""
    g = np.asarray(gli, dtype=float)
    n = max(min(EDGE_SAMPLES, len(g) // 10), 1)
    start, end = float(np.median(g[:n])), float(np.median(g[-n:]))
    if end - start < NO_WINDING_RISE:
        return {'hooked': start, 'single': None, 'double': None}
    if end - start < ONE_WINDING_RISE:
        return {'hooked': start, 'single': end, 'double': None}
    rate = np.abs(np.gradient(g, np.asarray(t_s, dtype=float)))
    between = (rate < plateau_rate) & (g > start + 0.5) & (g < end - 0.5)
    single = float(np.median(g[between])) if np.any(between) else None
    return {'hooked': start, 'single': single, 'double': end}


def set_levels(series: list[tuple[np.ndarray, np.ndarray]],
               plateau_rate: float = PLATEAU_RATE_PER_S) -> dict:
    """Levels of a set of (t_s, gli) series: medians over the series (the single level over
    those that rest between their windings or end wound once, the double level over those
    that wind twice, None if none does). ValueError if no single level can be measured."""
    each = [series_levels(t, g, plateau_rate) for t, g in series]
    singles = [e['single'] for e in each if e['single'] is not None]
    if not singles:
        raise ValueError('no demonstration rests between its first and its second winding '
                         f'or ends wound once (a rise of at least {NO_WINDING_RISE} in GLI): '
                         'the single-winding level cannot be measured')
    doubles = [e['double'] for e in each if e['double'] is not None]
    return {'hooked': float(np.median([e['hooked'] for e in each])),
            'single': float(np.median(singles)),
            'double': float(np.median(doubles)) if doubles else None,
            'demos_with_single_plateau': len(singles)}


def levels_text(levels: dict) -> str:
    """'hooked 0.87, one winding 1.79, two 2.80' (two: 'not demonstrated' without it)."""
    double = levels.get('double')
    return (f'hooked {levels["hooked"]:.2f}, one winding {levels["single"]:.2f}, two '
            + (f'{double:.2f}' if double is not None else 'not demonstrated'))
