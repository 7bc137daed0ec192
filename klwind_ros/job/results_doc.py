"""docs/results.md's tables, written by the runs that measured them.

A *section* of a Markdown page is the text between two markers::

    <!-- generated: main_kinematic -->
    ...
    <!-- end: main_kinematic -->

and it is the rendering of its *records*, the JSON files a run wrote, kept beside the page
in ``results/<section>/`` (and its figures in ``figures/<section>_*.png``):

- a main job (:class:`Kind.MAIN_JOB`): ``run.json`` (what ran, where, how long, stage 1's
  replay check), ``results.json`` (every case), ``baselines.json`` (if the stage ran);
- a sweep (:class:`Kind.SWEEP`): ``run.json``, ``spec.json``, ``sweep.json``.

:func:`publish` copies a finished run's records in and rewrites its section (the main job's
and the sweep's ``--docs``); :func:`render_page` rewrites every section from the records
kept, so a test can say that the page's tables are its records' (``python -m
klwind_ros.results_page --check``). The prose around the sections is written by hand and
stays short; the history of older figures is in git.
"""
from __future__ import annotations

import enum
import json
import re
import shutil
from pathlib import Path

from . import baselines as baseline_rows
from .cases import TARGETS, CaseResult
from .provenance import describe
from .report import invariants, replay_table, table

SECTION = re.compile(r'<!-- generated: (?P<name>[a-z0-9_]+) -->\n(?P<body>.*?)'
                     r'<!-- end: (?P=name) -->', re.S)


class Kind(enum.Enum):
    MAIN_JOB = 'main_job'
    SWEEP = 'sweep'


#: the records of each kind (run.json first: it says the kind); optional ones in brackets
RECORDS = {Kind.MAIN_JOB: ('run.json', 'results.json', '[baselines.json]'),
           Kind.SWEEP: ('run.json', 'spec.json', 'sweep.json')}


def _load(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f'{path}: {exc}') from None


def kind_of(folder: Path) -> Kind:
    """The kind of run in ``folder`` (its run.json's ``kind``)."""
    meta = _load(Path(folder) / 'run.json')
    try:
        return Kind(meta.get('kind'))
    except ValueError:
        raise ValueError(f'{folder / "run.json"}: kind {meta.get("kind")!r} is not one of '
                         + ', '.join(k.value for k in Kind)) from None


def render(folder: Path, figures_prefix: str | None = None) -> str:
    """The Markdown of the run whose records are in ``folder``; its figures linked as
    ``figures_prefix + name`` (None: none linked)."""
    folder = Path(folder)
    kind = kind_of(folder)
    meta = _load(folder / 'run.json')
    if kind is Kind.SWEEP:
        return _render_sweep(meta, _load(folder / 'spec.json'), _load(folder / 'sweep.json'))
    cases = [CaseResult.from_dict(d) for d in _load(folder / 'results.json')]
    base = (baseline_rows.from_json(_load(folder / 'baselines.json'))
            if (folder / 'baselines.json').exists() else None)
    return _render_main(meta, cases, base, figures_prefix)


def _render_main(meta: dict, cases: list[CaseResult], base, figures_prefix) -> str:
    missed = [r.name for r in cases if not r.meets_targets]
    met = len(cases) - len(missed)
    model = meta['model']
    out = [f'`{meta["command"]}` ({describe(meta)}): **{meta["seconds"]:.1f} s in all**, '
           f'exit status {meta["exit"]}; **{met} of {len(cases)} rows meet the targets**. The '
           f'model: {model["states"]} states from {model["demonstrations"]} {meta["world"]} '
           f'demonstrations (GLI levels {model["levels"]}).', '',
           'Stage 1, a shipped demonstration replayed by mock_baxter and recorded by the '
           'recorder over DDS, checked message by message:', '',
           replay_table(meta['replay']), '',
           'The grid and the robustness rows, planner and mock_baxter in closed loop over DDS, '
           'each measured from its recording:', '', table(cases), '',
           invariants(cases, meta['world'])]
    fed = [r for r in cases if r.estimator_within is not None]
    out += [''] * bool(fed) + [f'{r.name}: the band estimator\'s GLI within {TARGETS["gli_error"]} of the world '
            f'band\'s in {r.estimator_within:.0%} of its polygons; it published for '
            f'{r.estimator_published:.0%} of the joint states (none while a plunge points the '
            'object at the tool).' for r in fed]
    if base is not None:
        out += ['', 'The KL policy beside the replay baselines, in the core closed loop (the '
                'same arm and world; ' + meta.get('baseline_note', '') + '):', '',
                baseline_rows.table(base)]
    if figures_prefix and meta.get('figures'):
        out += ['', ' '.join(f'![{name}]({figures_prefix}{name})' for name in meta['figures'])]
    return '\n'.join(out) + '\n'


def _render_sweep(meta: dict, spec: dict, results: list[dict]) -> str:
    from .sweep import matrix
    met = sum(r['meets'] for r in results)
    models = list(dict.fromkeys(r['model'] for r in results))
    every = sum(all(r['meets'] for r in results if r['model'] == m) for m in models)
    settings = ', '.join(f'{k} {v}' for k, v in spec['settings'].items()) or 'none'
    found = meta.get('models_found', 0)
    trained = ('every model trained in the run' if not found else
               f'{found} of {meta.get("models", len(models))} models found in the folder, '
               'trained before the run')
    if meta['cells_run'] < meta['cells']:
        trained += f', {meta["cells"] - meta["cells_run"]} cells from an earlier run'
    return '\n'.join([
        f'`{meta["command"]}` ({describe(meta)}; {meta["seconds"]:.0f} s, {trained}): '
        f'the {spec["world"]} world, {len(models)} models ({", ".join(map(str, spec["states"]))}'
        f' states x trainer seeds {", ".join(map(str, spec["seeds"]))}), the KL policy with '
        f'each model\'s profile and the settings changed: {settings}; GLI feedback from '
        f'{spec.get("feedback", "world")}. **{met} of {len(results)} cells meet the targets'
        f'**, {every} of {len(models)} models in every condition. Windings reached, `!` '
        f'where a cell missed (the count, abs(w_T - w_ref) <= {TARGETS["gli_error"]}, no '
        'event but slip):', '', matrix(results)]) + '\n'


def replace_section(text: str, name: str, body: str, where: str = 'the page') -> str:
    """``text`` with section ``name``'s body replaced by ``body``; ValueError if the page
    has no such section."""
    found = [m for m in SECTION.finditer(text) if m.group('name') == name]
    if not found:
        raise ValueError(f'{where}: no section {name} (mark it with <!-- generated: {name} '
                         f'--> and <!-- end: {name} -->)')
    m = found[0]
    return text[:m.start('body')] + body + text[m.end('body'):]


def sections(text: str) -> list[str]:
    """The names of the page's sections, in order."""
    return [m.group('name') for m in SECTION.finditer(text)]


def section_text(text: str, name: str) -> str | None:
    """Section ``name``'s body in ``text`` (None: no such section)."""
    return next((m.group('body') for m in SECTION.finditer(text) if m.group('name') == name),
                None)


def _records(doc: Path, name: str) -> Path:
    return Path(doc).parent / 'results' / name


def render_page(doc: Path) -> str:
    """The page ``doc`` with every section rendered again from its records."""
    doc = Path(doc)
    text = doc.read_text()
    for name in sections(text):
        folder = _records(doc, name)
        if not (folder / 'run.json').exists():
            raise ValueError(f'{doc}: section {name} has no records ({folder / "run.json"})')
        text = replace_section(text, name, render(folder, f'figures/{name}_'), str(doc))
    return text


def check_section(doc: Path, name: str) -> None:
    """ValueError (one line) unless ``doc`` has a section ``name``: what a run that will
    publish into it checks before it starts, not after an hour."""
    try:
        text = Path(doc).read_text()
    except OSError as exc:
        raise ValueError(f'{doc}: {exc.strerror}') from None
    if name not in sections(text):
        replace_section(text, name, '', str(doc))


def write_page(path: Path, text: str) -> None:
    """``text`` to ``path`` atomically (a page is never left half written)."""
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(text)
    tmp.replace(path)


def publish(folder: Path, doc: Path, name: str) -> Path:
    """Copy the records of the finished run in ``folder`` (and the figures its run.json
    names) beside ``doc`` as section ``name``'s, and rewrite that section; the records a
    section had before are replaced (that is what publishing asks for)."""
    folder, doc = Path(folder), Path(doc)
    check_section(doc, name)
    kind = kind_of(folder)
    meta = _load(folder / 'run.json')
    files = []
    for record in RECORDS[kind]:
        optional = record.startswith('[')
        record = record.strip('[]')
        if (folder / record).exists():
            files.append(record)
        elif not optional:
            raise ValueError(f'{folder}: no {record} (not a finished {kind.value} run)')
    target = _records(doc, name)
    fresh = target.with_name(target.name + '.tmp')
    shutil.rmtree(fresh, ignore_errors=True)
    fresh.mkdir(parents=True)
    for record in files:
        shutil.copyfile(folder / record, fresh / record)
    shutil.rmtree(target, ignore_errors=True)
    fresh.replace(target)
    figures = doc.parent / 'figures'
    for figure in meta.get('figures', []):
        figures.mkdir(exist_ok=True)
        shutil.copyfile(folder / figure, figures / f'{name}_{figure}')
    text = replace_section(doc.read_text(), name, render(target, f'figures/{name}_'),
                           str(doc))
    write_page(doc, text)
    return doc
