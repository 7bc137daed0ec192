"""The KL policy beside the replay baselines, condition by condition, in the core closed loop.

One row per condition and controller: windings reached, abs(w_T - w_ref), hand-distance RMSE.
The main job prints the table (stage "baselines") and writes baselines.json; docs/results.md
shows the main job's, rendered from it (:mod:`.results_doc`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..core.control.baselines import ControllerKind
from ..core.control.config import PlannerConfig
from ..core.robot.arm import Disturbance
from ..core.simulation import run_model
from ..files import load_poses

PUSH = (0.15, 0.0, 0.0, -0.10, 0.0, 0.0, 0.0)
START_OFFSET = (0.08, 0.0, 0.0, -0.08, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Condition:
    name: str
    windings: int
    hand_ref_m: float
    disturbance: Disturbance = Disturbance()
    start_offset: tuple = (0.0,) * 7
    band_start: str = 'hooked'
    # the right arm's start (7,) rad, where the condition has its own (a world whose cases
    # start at the demonstration nearest H_ref); None: :func:`compare`'s
    start_right: tuple | None = None


def _disturbed(windings: int) -> tuple[Condition, ...]:
    """The conditions off the grid at 0.35 m that both worlds run, for ``windings``."""
    return (
        Condition('start off the demonstrations (s0 +0.08, e1 -0.08 rad)', windings, 0.35,
                  start_offset=START_OFFSET),
        Condition('joint-state noise 5 mrad', windings, 0.35, Disturbance(noise_rad=0.005)),
        Condition('command latency 30 ms', windings, 0.35, Disturbance(latency_s=0.03)),
        Condition('pushed at 4 s', windings, 0.35, Disturbance(push_at_s=4.0, push_rad=PUSH)),
        Condition('band already wound once', windings, 0.35, band_start='wound1'),
    )


CONDITIONS = (
    *(Condition('grid', w, h) for h in (0.20, 0.35, 0.45) for w in (1, 2)),
    *(Condition('held-out H_ref', 2, h) for h in (0.30, 0.39, 0.41)),
    *_disturbed(2),
)
#: the physics world (issue 16): its demonstrations wind once, so every condition asks for one
PHYSICS_CONDITIONS = (
    *(Condition('grid', 1, h) for h in (0.20, 0.35, 0.45)),
    Condition('held-out H_ref', 1, 0.30),
    *_disturbed(1),
)
KINDS = tuple(k.value for k in ControllerKind)


@dataclass
class BaselineRow:
    condition: str
    windings_wanted: int
    hand_ref_m: float
    results: dict          # controller -> (windings reached, abs(w_T - w_ref), RMSE m)
    events: dict = dataclasses.field(default_factory=dict)   # controller -> the world's events


def compare(model, demos, start_right, conditions=CONDITIONS, seconds: float = 13.0,
            kin=None, progress=None, world: str = 'kinematic', physics=None,
            settings: dict | None = None, workers: int | None = None,
            kinds: tuple = KINDS) -> list[BaselineRow]:
    """Every condition with every controller, from ``start_right`` (7,) rad, in the
    ``world`` (with ``physics``, :func:`~klwind_ros.core.band.world.make_world`), the planner
    with ``settings`` (PlannerConfig names) changed from its defaults; the controllers
    ``kinds`` (default: all, the KL policy and the replays).

    The runs are independent and deterministic (the noise has its own seed), so ``workers``
    processes (default: one per core, at most 4) share them; the rows are the same, in the
    same order, as one process makes (test_baselines)."""
    import os
    from concurrent.futures import ProcessPoolExecutor
    jobs = [(c, kind) for c in conditions for kind in kinds]
    context = (model, demos, np.asarray(start_right, dtype=float), float(seconds), world,
               physics, dict(settings or {}))
    workers = min(os.cpu_count() or 1, 4) if workers is None else max(int(workers), 1)
    if workers > 1 and len(jobs) > 1:
        pool = ProcessPoolExecutor(min(workers, len(jobs)), initializer=_set_context,
                                   initargs=(context,))
        results = pool.map(_run, jobs)
    else:
        pool = None
        _set_context(context, kin)
        results = map(_run, jobs)
    rows, by_condition = [], {}
    try:
        for (c, kind), result in zip(jobs, results):
            by_condition.setdefault(c, {})[kind] = result
            if len(by_condition[c]) < len(kinds):
                continue
            done = by_condition.pop(c)
            rows.append(BaselineRow(c.name, c.windings, c.hand_ref_m,
                                    {k: done[k][0] for k in kinds},
                                    {k: done[k][1] for k in kinds}))
            if progress is not None:
                progress(rows[-1])
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return rows


_CONTEXT: dict = {}


def _set_context(context: tuple, kin=None) -> None:
    """What every run shares (a worker's initializer; kinematics built once per process)."""
    from ..core.robot.kinematics import BaxterKinematics
    _CONTEXT['args'] = context
    _CONTEXT['kin'] = kin or _CONTEXT.get('kin') or BaxterKinematics()
    _CONTEXT['left'] = load_poses()['left_hold']


def _run(job: tuple) -> tuple:
    """One condition with one controller: ((windings, abs(w_T - w_ref), RMSE m), events)."""
    c, kind = job
    model, demos, start_right, seconds, world, physics, settings = _CONTEXT['args']
    return run_condition(model, c, kind, start_right, seconds, world, physics, settings,
                         demos, _CONTEXT['kin'], _CONTEXT['left'])


def condition_config(model, c: Condition, settings: dict | None = None) -> PlannerConfig:
    """The planner's settings for condition ``c`` on ``model``: its defaults with
    ``settings`` changed, the condition's target, the ticks scaled to the model's rate."""
    return dataclasses.replace(PlannerConfig(), **(settings or {}), windings=c.windings,
                               H_ref=c.hand_ref_m).scaled_to(float(model.header['rate_hz']))


def run_condition(model, c: Condition, kind: str, start_right, seconds: float,
                  world: str = 'kinematic', physics=None, settings: dict | None = None,
                  demos=None, kin=None, left=None, feedback: str = 'world') -> tuple:
    """One condition ``c`` with one controller ``kind`` in the core closed loop, the planner
    with ``settings`` changed from its defaults and its GLI feedback from ``feedback`` (the
    world's band or the band estimator, :class:`~klwind_ros.core.simulation.Feedback`):
    ((windings reached, abs(w_T - w_ref), hand RMSE m), the world's events, sorted). What
    :func:`compare` and the sweeps (:mod:`.sweep`) run for each of their cells."""
    start = start_right if c.start_right is None else c.start_right
    run, ctrl = run_model(model, condition_config(model, c, settings), seconds, world=world,
                          disturbance=c.disturbance,
                          start_right=np.asarray(start, dtype=float)
                          + np.array(c.start_offset), left=left, kin=kin,
                          band_start=c.band_start, physics=physics, controller=kind,
                          demos=demos, feedback=feedback)
    return ((run.windings(model.levels), float(abs(run.gli[-1] - ctrl.w_ref_)),
             run.hand_rmse_m(c.hand_ref_m)), sorted({e for _, e in run.events}))


def to_json(rows: list[BaselineRow]) -> list[dict]:
    """The rows as baselines.json holds them."""
    return [{'condition': r.condition, 'windings': r.windings_wanted, 'H_ref_m': r.hand_ref_m,
             'results': {k: {'windings_reached': v[0], 'gli_error': v[1], 'hand_rmse_m': v[2],
                             'events': r.events.get(k, [])} for k, v in r.results.items()}}
            for r in rows]


def from_json(data: list[dict]) -> list[BaselineRow]:
    """:func:`to_json`'s rows back (the docs' tables are rendered from baselines.json)."""
    return [BaselineRow(d['condition'], d['windings'], d['H_ref_m'],
                        {k: (v['windings_reached'], v['gli_error'], v['hand_rmse_m'])
                         for k, v in d['results'].items()},
                        {k: v['events'] for k, v in d['results'].items()}) for d in data]


def table(rows: list[BaselineRow]) -> str:
    """The markdown table; with an events column (per controller) where any run had one."""
    with_events = any(any(r.events.values()) for r in rows)
    head = ('| condition | case | ' + ' | '.join(
        f'{k}: windings, abs(w_T - w_ref), RMSE (cm)' for k in KINDS) + ' |'
        + (f' events ({" / ".join(KINDS)}) |' if with_events else ''))
    lines = [head, '|' + '---|' * (2 + len(KINDS) + with_events)]
    for r in rows:
        cells = [f'{n} / {r.windings_wanted}, {e:.3f}, {100 * rmse:.1f}'
                 for n, e, rmse in (r.results[k] for k in KINDS)]
        if with_events:
            cells.append(' / '.join(', '.join(r.events.get(k, [])) or 'none' for k in KINDS))
        lines.append(f'| {r.condition} | {r.windings_wanted}:{r.hand_ref_m:.2f} | '
                     + ' | '.join(cells) + ' |')
    return '\n'.join(lines)
