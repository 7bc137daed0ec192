"""Sweeps: models x conditions x controllers in the core closed loop, on Dask distributed.

A sweep is a spec (:class:`SweepSpec`, a YAML file: ``python -m klwind_ros.sweep --help``)
and an output folder. Its models (latent states x trainer seeds, trained on the world
profile's demonstrations) and its cells (one model, one condition of
:mod:`.baselines`, one controller) are Dask tasks, the cells depending on their model; each
finished model and cell is written to the folder at once, atomically, and a sweep started
again on the same folder runs only what is not there (resumable). The cells run
:func:`.baselines.run_condition`, the main job's baseline runs, so a sweep's figure is the
main job's for the same model and condition.

Dask distributed, not Ray (the README's dependency table): the cells are coarse (seconds to
a minute each) and few (hundreds), so a task graph with dependencies and ``as_completed`` is
all they need; Dask is two pure-Python wheels, where Ray is a 60-MB binary with its own
object store and dashboard processes on a 2-core machine.
"""
from __future__ import annotations

import dataclasses
import json
import os
import re
import tempfile
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from ..core.band.world import WorldKind
from ..core.control.baselines import ControllerKind
from ..core.control.config import PlannerConfig, names as planner_names
from ..core.simulation import Feedback
from .baselines import CONDITIONS, PHYSICS_CONDITIONS, Condition
from .provenance import provenance

#: what ``conditions:`` may name besides single conditions: every grid case, or all
CONDITION_SETS = ('grid', 'all')


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: ``world`` (a world profile, config/profiles.yaml), the models (``states`` x
    ``seeds``, ``iterations`` of EM each; default the trainer's), the ``conditions`` (``grid``,
    ``all``, or names of :mod:`.baselines` conditions, e.g. ``command latency 30 ms``), the
    ``controllers`` (``kl``, ``replay``, ``replay-closed-loop``), planner ``settings`` on top
    of each model's profile, ``seconds`` a case (default: the profile's case length), and
    where the planner's GLI feedback comes from (``feedback``: ``world``, the world's band, or
    ``estimator``, the band estimator on the joints; physics only)."""

    world: str = WorldKind.KINEMATIC.value
    states: tuple = (2000,)
    seeds: tuple = (0,)
    iterations: int | None = None
    conditions: tuple = ('grid',)
    controllers: tuple = (ControllerKind.KL.value,)
    settings: dict = field(default_factory=dict)
    seconds: float | None = None
    feedback: str = 'world'

    def __post_init__(self) -> None:
        from ..data.profiles import load_profiles
        if self.world not in load_profiles():
            raise ValueError(f'world: {self.world!r} is not a world profile '
                             f'({sorted(load_profiles())})')
        for name in ('states', 'seeds'):
            values = getattr(self, name)
            if not values or not all(isinstance(v, int) and not isinstance(v, bool)
                                     and v >= (2 if name == 'states' else 0) for v in values):
                raise ValueError(f'{name}: a list of integers, got {values!r}')
        if self.iterations is not None and not (isinstance(self.iterations, int)
                                                and self.iterations >= 1):
            raise ValueError(f'iterations: an integer >= 1, got {self.iterations!r}')
        kinds = [k.value for k in ControllerKind]
        if not self.controllers or set(self.controllers) - set(kinds):
            raise ValueError(f'controllers: some of {kinds}, got {list(self.controllers)}')
        unknown = sorted(set(self.settings) - set(planner_names()))
        if unknown:
            raise ValueError(f'settings: not planner settings: {unknown}')
        if self.seconds is not None and not (isinstance(self.seconds, (int, float))
                                             and 0 < self.seconds <= 600):
            raise ValueError(f'seconds: in (0, 600], got {self.seconds!r}')
        feedback = [f.value for f in Feedback]
        if self.feedback not in feedback:
            raise ValueError(f'feedback: one of {feedback}, got {self.feedback!r}')
        if self.feedback == Feedback.ESTIMATOR.value and self.world != WorldKind.PHYSICS.value:
            raise ValueError('feedback: the estimator counts the plunge on the physics world\'s '
                             f'tool, not in the {self.world} world')
        self.condition_list()            # names checked

    def condition_list(self) -> list[Condition]:
        """The conditions named, in order: ``grid`` is the paper's grid in both worlds (one
        and two windings x 0.20, 0.35, 0.45 m), ``all`` the grid and the world's baseline
        conditions off it (:mod:`.baselines`)."""
        grid = [c for c in CONDITIONS if c.name == 'grid']
        own = PHYSICS_CONDITIONS if self.world == WorldKind.PHYSICS.value else CONDITIONS
        every = grid + [c for c in own if c.name != 'grid']
        known = {c.name for c in every}
        wrong = sorted(set(self.conditions) - known - set(CONDITION_SETS))
        if wrong or not self.conditions:
            raise ValueError(f'conditions: {wrong or "none"}: not {list(CONDITION_SETS)} or a '
                             f'condition of the {self.world} world ({sorted(known)})')
        if 'all' in self.conditions:
            return every
        return [c for c in every if c.name in self.conditions]


def load_spec(path: str | Path) -> SweepSpec:
    """A :class:`SweepSpec` from a YAML file; ValueError naming the file."""
    from ..core.yaml_map import read_mapping
    path = Path(path)
    data = read_mapping(path, 'a sweep spec')
    fields = {f.name for f in dataclasses.fields(SweepSpec)}
    unknown = sorted(set(data) - fields)
    if unknown:
        raise ValueError(f'{path}: unknown keys {unknown} (a sweep spec has {sorted(fields)})')
    for key in ('states', 'seeds', 'conditions', 'controllers'):
        if key in data:
            value = data[key]
            data[key] = tuple(value) if isinstance(value, list) else (value,)
    try:
        return SweepSpec(**data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{path}: {exc}') from None


@dataclass(frozen=True)
class Cell:
    """One run of a sweep: a model, a condition, a controller."""

    model: str                 # the model's key, e.g. 's3000_seed0'
    condition: Condition
    controller: str

    @property
    def key(self) -> str:
        slug = re.sub(r'[^a-z0-9]+', '-', self.condition.name.lower()).strip('-')
        return (f'{self.model}__{slug}__{self.condition.windings}-'
                f'{self.condition.hand_ref_m:.3f}__{self.controller}')


def model_key(states: int, seed: int) -> str:
    return f's{states}_seed{seed}'


def cells(spec: SweepSpec) -> list[Cell]:
    return [Cell(model_key(k, s), c, kind) for k in spec.states for s in spec.seeds
            for c in spec.condition_list() for kind in spec.controllers]


def _write_json(path: Path, data) -> None:
    """``data`` as JSON at ``path``, atomically (a cell half written is no cell)."""
    fd, tmp = tempfile.mkstemp(prefix='.' + path.name + '.', suffix='.tmp', dir=path.parent)
    try:
        with os.fdopen(fd, 'w') as out:
            json.dump(data, out, indent=1, sort_keys=True)
            out.write('\n')
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def train_model(world: str, states: int, seed: int, iterations: int | None,
                path: str) -> str:
    """Train one model of the world profile's demonstrations at ``path`` (a task; a model
    already there is kept: the sweep resumes)."""
    if Path(path).exists():
        return path
    from ..data import model_file
    from ..data.profiles import world_profile
    from ..data.training import TrainerConfig, train
    config = TrainerConfig(states=states, seed=seed)
    if iterations is not None:
        config = dataclasses.replace(config, iterations=iterations)
    model = train(world_profile(world).demo_bags(), config, log=lambda line: None)
    model_file.save(model, path)
    return path


@lru_cache(maxsize=4)
def _model(path: str):
    """A model file loaded once per worker process: a worker runs many cells of each model
    (the file is never rewritten during a sweep: a model there is kept, not retrained)."""
    from ..data import model_file
    return model_file.load(path)


def run_cell(model_path: str, cell: Cell, settings: dict, seconds: float | None,
             path: str, feedback: str = 'world') -> dict:
    """One cell in the core closed loop (a task): the model's world and settings
    (its profile), ``settings`` on top, from its first training bag's start; the result is
    written to ``path`` and returned."""
    import numpy as np

    from ..core.robot.joints import RIGHT_ARM
    from ..data import bagio
    from .baselines import run_condition
    t0 = time.monotonic()
    model = _model(model_path)
    profile = model.profile
    c = cell.condition
    bag = model.header['data'][0]['bag']
    start = np.asarray(bagio.read_joint_states(bag, RIGHT_ARM).position[0], dtype=float)
    demos = None
    if cell.controller != ControllerKind.KL.value:
        from ..core.band.scene import scene_from_dict
        from ..data.training_data import demo_tracks
        demos = demo_tracks([Path(d['bag']) for d in model.header['data']],
                            float(model.header['rate_hz']),
                            scene_from_dict(model.header['scene']))
    seconds = seconds or profile.case_seconds(c.windings)
    (windings, error, rmse), events = run_condition(
        model, c, cell.controller, start, seconds, profile.world, profile.physics,
        {**profile.planner, **settings}, demos, feedback=feedback)
    result = {'model': cell.model, 'states': model.n_states, 'condition': c.name,
              'windings_wanted': c.windings, 'H_ref_m': c.hand_ref_m,
              'controller': cell.controller, 'seconds': seconds,
              'windings_reached': int(windings), 'gli_error': error, 'hand_rmse_m': rmse,
              'events': events, 'meets': bool(windings == c.windings and error <= 0.15
                                              and not set(events) - {'slip'}),
              'wall_s': time.monotonic() - t0}
    _write_json(Path(path), result)
    return result


def run(spec: SweepSpec, out: Path, address: str | None = None, workers: int | None = None,
        log=print, command: str | None = None) -> list[dict]:
    """Run ``spec`` into ``out`` on a Dask cluster (``address``, or a local one of
    ``workers`` processes, default one per core); returns every cell's result, in the spec's
    order. Models and cells already in ``out`` are not run again. ``out/run.json`` says
    where the figures come from (:func:`.provenance.provenance`, the ``command``, the
    seconds of this invocation and how many cells it ran)."""
    from distributed import Client, LocalCluster, as_completed
    out = Path(out)
    started = time.monotonic()
    meta = provenance()
    (out / 'models').mkdir(parents=True, exist_ok=True)
    (out / 'cells').mkdir(exist_ok=True)
    spec_file = out / 'spec.json'
    # with the planner's defaults: a folder whose cells ran under other defaults (an older
    # release) is another sweep, not one to resume
    spec_data = json.loads(json.dumps({**dataclasses.asdict(spec), 'planner_defaults':
                                       dataclasses.asdict(PlannerConfig())}))
    if spec_file.exists() and json.loads(spec_file.read_text()) != spec_data:
        raise ValueError(f'{out}: holds another sweep (its spec.json differs: another spec or '
                         "the planner's defaults changed); give a new folder")
    _write_json(spec_file, spec_data)
    todo = cells(spec)
    done = {c.key: json.loads((out / 'cells' / f'{c.key}.json').read_text())
            for c in todo if (out / 'cells' / f'{c.key}.json').exists()}
    left = [c for c in todo if c.key not in done]
    model_keys = sorted({c.model for c in todo})
    found = sum((out / 'models' / f'{key}.npz').exists() for key in model_keys)
    log(f'sweep {out}: {len(todo)} cells ({len(spec.states) * len(spec.seeds)} models x '
        f'{len(spec.condition_list())} conditions x {len(spec.controllers)} controllers), '
        f'{len(done)} done already, {len(left)} to run')
    if left:
        cluster = None
        if address is None:
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                   threads_per_worker=1, processes=True,
                                   dashboard_address=None)
        with Client(address or cluster) as client:
            log(f'  cluster: {client.scheduler.address}, '
                f'{len(client.scheduler_info()["workers"])} workers')
            models = {}
            for key in sorted({c.model for c in left}):
                states, seed = (int(v) for v in re.match(r's(\d+)_seed(\d+)', key).groups())
                models[key] = client.submit(train_model, spec.world, states, seed,
                                            spec.iterations,
                                            str((out / 'models' / f'{key}.npz').resolve()),
                                            key=f'train-{key}', pure=False)
            futures = {client.submit(run_cell, models[c.model], c, dict(spec.settings),
                                     spec.seconds,
                                     str((out / 'cells' / f'{c.key}.json').resolve()),
                                     spec.feedback, key=f'cell-{c.key}', pure=False): c
                       for c in left}
            t0 = time.monotonic()
            for k, future in enumerate(as_completed(futures), 1):
                r = future.result()
                done[futures[future].key] = r
                log(f'  [{k}/{len(left)}] {r["model"]} {r["condition"]} '
                    f'{r["windings_wanted"]}:{r["H_ref_m"]:.2f} {r["controller"]}: '
                    f'{r["windings_reached"]} windings, abs(w_T - w_ref) '
                    f'{r["gli_error"]:.3f}, RMSE {100 * r["hand_rmse_m"]:.1f} cm, events '
                    f'{", ".join(r["events"]) or "none"} ({r["wall_s"]:.0f} s; '
                    f'{time.monotonic() - t0:.0f} s in all)')
        if cluster is not None:
            cluster.close()
    results = [done[c.key] for c in todo]
    _write_json(out / 'sweep.json', results)
    (out / 'sweep.md').write_text(matrix(results) + '\n\n' + table(results) + '\n')
    _write_json(out / 'run.json', {**meta, 'kind': 'sweep', 'command': command,
                                   'seconds': round(time.monotonic() - started, 1),
                                   'cells_run': len(left), 'cells': len(todo),
                                   'models': len(model_keys), 'models_found': found})
    return results


def matrix(results: list[dict]) -> str:
    """Models down, cases across: the windings reached, ``!`` where the cell missed the
    targets (short of the count, abs(w_T - w_ref) over 0.15, or an event but slip); the last
    row counts the cells met per case."""
    columns = list(dict.fromkeys((r['condition'], r['windings_wanted'], r['H_ref_m'],
                                  r['controller']) for r in results))
    short = {'grid': 'grid', 'held-out H_ref': 'held-out'}
    heads = [f'{short.get(c, c.split(" (")[0])} {w}:{h:.2f}' for c, w, h, _ in columns]
    lines = ['| model | ' + ' | '.join(heads) + ' | met |', '|---' * (len(heads) + 2) + '|']
    for model in dict.fromkeys(r['model'] for r in results):
        mine = {(r['condition'], r['windings_wanted'], r['H_ref_m'], r['controller']): r
                for r in results if r['model'] == model}
        cells = [f'{mine[c]["windings_reached"]}{"" if mine[c]["meets"] else "!"}'
                 if c in mine else '' for c in columns]
        lines.append(f'| {model} | ' + ' | '.join(cells)
                     + f' | {sum(r["meets"] for r in mine.values())} of {len(mine)} |')
    by_column = [[r for r in results
                  if (r['condition'], r['windings_wanted'], r['H_ref_m'], r['controller']) == c]
                 for c in columns]
    lines.append('| **met** | ' + ' | '.join(f'{sum(r["meets"] for r in rs)} of {len(rs)}'
                                             for rs in by_column)
                 + f' | **{sum(r["meets"] for r in results)} of {len(results)}** |')
    return '\n'.join(lines)


def table(results: list[dict]) -> str:
    """One row per cell, then per model how many cells met the targets (the intended count,
    abs(w_T - w_ref) <= 0.15, no event but slip)."""
    lines = ['| model | condition | case | controller | windings | abs(w_T - w_ref) | '
             'RMSE (cm) | events | meets |', '|---|---|---|---|---|---|---|---|---|']
    for r in results:
        lines.append(f'| {r["model"]} ({r["states"]} states) | {r["condition"]} | '
                     f'{r["windings_wanted"]}:{r["H_ref_m"]:.2f} | {r["controller"]} | '
                     f'{r["windings_reached"]} | {r["gli_error"]:.3f} | '
                     f'{100 * r["hand_rmse_m"]:.1f} | {", ".join(r["events"]) or "none"} | '
                     f'{"yes" if r["meets"] else "no"} |')
    lines += ['', '| model | cells meeting the targets |', '|---|---|']
    for model in dict.fromkeys(r['model'] for r in results):
        mine = [r for r in results if r['model'] == model]
        lines.append(f'| {model} | {sum(r["meets"] for r in mine)} of {len(mine)} |')
    return '\n'.join(lines)
