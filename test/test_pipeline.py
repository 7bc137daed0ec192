"""The main job, reduced: record, train (fewer states), one grid case in closed loop over DDS,
and the report (issue 6: a CI-sized version of the whole pipeline, about 1.5 minutes)."""
import json
import re
import subprocess
import sys

from conftest import REPO


def pipeline(out, states, case, seconds, *more):
    return subprocess.run(
        [sys.executable, '-m', 'klwind_ros.pipeline', '--out', str(out), '--states',
         str(states), '--cases', *case.split(), '--no-robustness', '--no-baselines',
         '--seconds', str(seconds), *map(str, more)],
        capture_output=True, text=True, timeout=600, cwd=REPO)


def test_reduced_pipeline_end_to_end(tmp_path):
    out = tmp_path / 'main'
    page = tmp_path / 'docs' / 'results.md'
    page.parent.mkdir()
    page.write_text('# Results\n\n<!-- generated: main_kinematic -->\nold\n'
                    '<!-- end: main_kinematic -->\n\nprose stays\n')
    result = pipeline(out, 800, '2:0.20', 12, '--docs', page)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    text = result.stdout
    assert '| demo_00 | 10026 of 10026 | yes |' in text
    rows = json.loads((out / 'results.json').read_text())
    assert [r['name'] for r in rows] == ['closed_loop_w2_H0.20']
    row, = rows
    # what the system did, measured from the recording of the world's own topics
    assert row['windings_reached'] == 2
    assert row['gli_error'] <= 0.15
    assert row['hand_rmse_m'] <= 0.03
    assert row['outside_limits'] == 0 and row['commands'] > 1000
    assert row['meets_targets'] and row['verdict'] == 'meets the targets'
    last = text.strip().splitlines()
    folder = re.search(r'output folder: (.+)', text).group(1)
    assert folder == str(out) and any('output folder' in line for line in last[-8:])
    for name in ('model.npz', 'results.json', 'fig6_gli_hand_distance.png',
                 'fig7_band_and_object.png', 'closed_loop_w2_H0.20'):
        assert (out / name).exists(), name
    check_bag_tool_score(out, row, tmp_path)
    check_the_page(out, row, page)


def check_the_page(out, row, page):
    """The job wrote its section of the results page from this run's records (issue 35:
    the page's tables are a fresh results.json's), and the page checker tells a table edited
    by hand from its records."""
    text = page.read_text()
    assert 'old' not in text and text.endswith('prose stays\n')
    meta = json.loads((page.parent / 'results' / 'main_kinematic' / 'run.json').read_text())
    assert meta['kind'] == 'main_job' and meta['exit'] == 0 and 'commit' in meta
    assert json.loads((page.parent / 'results' / 'main_kinematic' / 'results.json')
                      .read_text()) == [row]
    line, = [li for li in text.splitlines() if li.startswith('| closed_loop_w2_H0.20 |')]
    cells = [c.strip() for c in line.strip('|').split('|')]
    assert cells[2] == f'2 / {row["windings_reached"]}'
    assert float(cells[4]) == round(row['gli_final'], 3)
    assert float(cells[7]) == round(row['hand_rmse_m'], 3)
    assert '| demo_00 | 10026 of 10026 | yes |' in text
    assert (out / 'report.md').read_text().count(line) == 1
    for name in meta['figures']:
        assert (page.parent / 'figures' / f'main_kinematic_{name}').exists(), name
    check = [sys.executable, '-m', 'klwind_ros.results_page', str(page), '--check']
    assert subprocess.run(check, capture_output=True, cwd=REPO).returncode == 0
    page.write_text(text.replace(line, line.replace(cells[4], f'{row["gli_final"] + 0.2:.3f}')))
    result = subprocess.run(check, capture_output=True, text=True, cwd=REPO)
    assert result.returncode == 1 and 'main_kinematic' in result.stdout


def score(out, *args):
    return subprocess.run(
        [sys.executable, '-m', 'klwind_ros.bag_tool', 'score', str(out / 'closed_loop_w2_H0.20'),
         '--model', str(out / 'model.npz'), *args], capture_output=True, text=True,
        timeout=300, cwd=REPO)


def check_bag_tool_score(out, row, tmp_path):
    """``bag_tool score`` on the job's own case bag gives the job's own figures (issue 37,
    item 7); from the band polygons and joint states alone (a real robot's bag, without the
    world's topics) the same to within what the world's sensor-free measure and the
    polygon's can differ; asked for a count the run did not reach, it says so and exits 1."""
    scored = tmp_path / 'score.json'
    result = score(out, '--windings', '2', '--H-ref', '0.20', '--json', str(scored))
    assert result.returncode == 0, result.stdout + result.stderr
    got = json.loads(scored.read_text())
    for key in ('windings_reached', 'commands', 'clamped', 'events', 'outside_limits'):
        assert got[key] == row[key], key
    for key in ('gli_final', 'gli_error', 'hand_rmse_m', 'w_ref'):
        assert abs(got[key] - row[key]) < 1e-9, key
    assert got['measured_by'] == 'world' and 'meets the targets' in result.stdout
    band = tmp_path / 'band.json'
    result = score(out, '--windings', '2', '--H-ref', '0.20', '--source', 'band',
                   '--json', str(band))
    assert result.returncode == 0, result.stdout + result.stderr
    got = json.loads(band.read_text())
    assert got['measured_by'] == 'band' and got['windings_reached'] == 2
    assert abs(got['gli_final'] - row['gli_final']) < 0.01
    assert abs(got['hand_rmse_m'] - row['hand_rmse_m']) < 0.002
    result = score(out, '--windings', '1', '--H-ref', '0.20', '--json', str(band))
    assert result.returncode == 2 and 'exists' in result.stderr     # never overwritten
    result = score(out, '--windings', '1', '--H-ref', '0.35')
    assert result.returncode == 1 and 'short: 2 windings' in result.stdout
    assert 'RMSE' in result.stdout.split('short:')[1]


def test_a_case_that_misses_its_targets_fails_the_job(tmp_path):
    """A 2 s run cannot wind: the job reports the misses and exits 1. The two cases run side
    by side (``--parallel-cases 2``, each in a ROS domain of its own: one mock's joint states
    heard by the other's planner would show as commands in both bags), their rows in the
    order asked."""
    out = tmp_path / 'main'
    result = pipeline(out, 300, '2:0.35 1:0.35', 2, '--parallel-cases', '2')
    assert result.returncode == 1, result.stdout[-3000:] + result.stderr[-3000:]
    rows = json.loads((out / 'results.json').read_text())
    assert [r['name'] for r in rows] == ['closed_loop_w2_H0.35', 'closed_loop_w1_H0.35']
    for row in rows:
        assert not row['meets_targets'] and row['verdict'].startswith('short: ')
        # one planner's commands: at most 2 s at 100 Hz (both planners heard would be twice
        # that); below, only that it commanded: a loaded host ticks late (130 in one CI run)
        assert 0 < row['commands'] <= 320, row['commands']
    assert 'Short of them: closed_loop_w2_H0.35, closed_loop_w1_H0.35.' in result.stdout


def test_the_planners_parameters_are_built_as_its_config(tmp_path):
    """Issue 35: a case's planner parameters come from a PlannerConfig (the node's starting
    point, the model's profile on its defaults, with the row's settings and the target), not
    from merged dicts: only what differs is passed, so the profile's settings stay the
    model's; a faster model keeps the ticks' durations and is controlled at 100 Hz; a name
    that is no setting, or a value out of range, fails in the job."""
    from types import SimpleNamespace

    import pytest

    from klwind_ros.job.main_job import Job
    model = SimpleNamespace(profile=SimpleNamespace(planner={'lookahead': 5, 'horizon': 1700}))
    job = Job(tmp_path, None, 20.0, 300)
    assert job.planner_parameters(model, 2, 0.35) == {'windings': 2, 'H_ref': 0.35}
    assert job.planner_parameters(model, 1, 0.2, {'lookahead': 7, 'horizon': 1700}) == \
        {'windings': 1, 'H_ref': 0.2, 'lookahead': 7}
    fast = Job(tmp_path, None, 20.0, 300, rate_hz=1000.0)
    assert fast.planner_parameters(model, 2, 0.35) == {
        'windings': 2, 'H_ref': 0.35, 'horizon': 10000, 'settle_ticks': 1500,
        'lookahead': 150, 'control_rate_hz': 100.0}
    with pytest.raises(ValueError, match='lookahed: not a planner setting'):
        job.planner_parameters(model, 1, 0.2, {'lookahed': 7})
    with pytest.raises(ValueError, match='lookahead: -7 is outside'):
        job.planner_parameters(model, 1, 0.2, {'lookahead': -7})


def test_a_case_the_model_cannot_reach_is_reported_not_run(tmp_path):
    """H_ref outside the hand distances of the model's states (the planner would refuse to
    configure): the job reports the case as not demonstrated, a miss, and starts no node
    (no bag, no log in the output folder)."""
    from types import SimpleNamespace

    from klwind_ros.job.main_job import Job
    job = Job(tmp_path, None, 20.0, 300, 'physics')
    model = SimpleNamespace(levels={'hooked': 0.85, 'single': 1.85, 'double': 2.82},
                            header={'scene': job.geom.to_dict()},
                            state_hand_distance_m=[0.197, 0.30, 0.371])
    for windings in (1, 2):
        result = job.case('far', 'grid', f'{windings}:0.45', tmp_path / 'm.npz', model, [0] * 7)
        assert not result.meets_targets and result.commands == 0
        assert result.verdict == ('short: not demonstrated: H_ref outside the model\'s '
                                  '[0.20, 0.37] m'), result.verdict
    assert not [p for p in tmp_path.iterdir() if p.name != 'ros_log']
