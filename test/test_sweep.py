"""The sweep command (issue 32, deliver 3): a two-cell sweep on a local Dask cluster of two
processes, read back against the same runs made in this process, resumed without running
anything again, and bad specs refused in one line."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SPEC = """world: kinematic
states: [40]
seeds: [0]
iterations: 1
conditions: ['command latency 30 ms', 'joint-state noise 5 mrad']
controllers: [kl]
seconds: 4.0
"""


def sweep(*args):
    return subprocess.run([sys.executable, '-m', 'klwind_ros.sweep', *map(str, args)],
                          capture_output=True, text=True, timeout=600, cwd=REPO)


def test_a_two_cell_sweep_on_a_local_cluster_resumes_and_matches_the_core_loop(tmp_path):
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio, model_file
    from klwind_ros.job.baselines import CONDITIONS, run_condition
    spec = tmp_path / 'spec.yaml'
    spec.write_text(SPEC)
    out = tmp_path / 'out'
    first = sweep(spec, '--out', out, '--workers', 2)
    assert first.returncode in (0, 1), first.stderr
    assert '2 cells' in first.stdout and '0 done already, 2 to run' in first.stdout
    assert 'workers' in first.stdout and '[2/2]' in first.stdout, first.stdout
    results = json.loads((out / 'sweep.json').read_text())
    assert [r['condition'] for r in results] == ['joint-state noise 5 mrad',
                                                 'command latency 30 ms']
    assert (first.returncode == 0) == all(r['meets'] for r in results)
    met = sum(r['meets'] for r in results)
    assert '| s40_seed0 | ' in (out / 'sweep.md').read_text()
    assert f'{met} of 2 |' in (out / 'sweep.md').read_text()
    # the same runs here, on the model the sweep trained: the same figures
    model = model_file.load(out / 'models' / 's40_seed0.npz')
    assert model.header['parameters']['states_requested'] == 40
    start = bagio.read_joint_states(model.header['data'][0]['bag'], RIGHT_ARM).position[0]
    by_name = {c.name: c for c in CONDITIONS}
    for r in results:
        (windings, error, rmse), events = run_condition(model, by_name[r['condition']], 'kl',
                                                        start, 4.0)
        assert r['windings_reached'] == windings and r['events'] == events
        assert abs(r['gli_error'] - error) < 1e-12 and abs(r['hand_rmse_m'] - rmse) < 1e-12
    cell_files = sorted((out / 'cells').glob('*.json'))
    assert len(cell_files) == 2
    stamps = [p.stat().st_mtime_ns for p in cell_files]
    again = sweep(spec, '--out', out, '--workers', 2)
    assert again.returncode == first.returncode, again.stderr
    assert '2 done already, 0 to run' in again.stdout and 'cluster' not in again.stdout
    assert [p.stat().st_mtime_ns for p in cell_files] == stamps
    assert json.loads((out / 'sweep.json').read_text()) == results
    assert np.isfinite([r['hand_rmse_m'] for r in results]).all()
    # cells run under other planner defaults (an older release) are not resumed
    recorded = json.loads((out / 'spec.json').read_text())
    recorded['planner_defaults']['lookahead'] += 1
    (out / 'spec.json').write_text(json.dumps(recorded))
    older = sweep(spec, '--out', out, '--workers', 2)
    assert older.returncode == 2 and "planner's defaults" in older.stderr, older.stderr
    assert [p.stat().st_mtime_ns for p in cell_files] == stamps


def test_bad_sweeps_are_one_line(tmp_path):
    out = tmp_path / 'out'
    for text, words in (('world: moon\n', 'moon'), ('states: [0]\n', 'states'),
                        ('conditions: [windy]\n', 'windy'), ('settings: {bogus: 1}\n', 'bogus'),
                        ('colour: red\n', 'colour'), ('feedback: camera\n', 'camera'),
                        ('feedback: estimator\n', 'not in the kinematic world')):
        spec = tmp_path / 'bad.yaml'
        spec.write_text(text)
        result = sweep(spec, '--out', out)
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1, result.stderr
        assert str(spec) in lines[0] and words in lines[0], lines[0]
    assert not out.exists()
    spec = tmp_path / 'one.yaml'
    spec.write_text(SPEC)
    (out / 'models').mkdir(parents=True)
    (out / 'spec.json').write_text('{"world": "physics"}')
    result = sweep(spec, '--out', out)
    assert result.returncode == 2 and 'another sweep' in result.stderr, result.stderr
