"""python -m klwind_ros.simulate: the core closed loop as a command."""
import json
import subprocess
import sys

import pytest

from conftest import REPO

FIELDS = {'windings_reached', 'gli_final', 'gli_error', 'hand_rmse_m', 'hand_final_m',
          'events', 'commands_clamped', 'w_ref', 'H_ref_m', 'commands'}


def simulate(*args):
    return subprocess.run([sys.executable, '-m', 'klwind_ros.simulate', *args],
                          capture_output=True, text=True, timeout=300, cwd=REPO)


def test_json_output(small_model):
    result = simulate('--model', str(small_model), '--windings', '1', '--H-ref', '0.30',
                      '--seconds', '2', '--noise-rad', '0.002', '--json')
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert FIELDS <= set(out)
    assert out['commands'] == 200 and out['windings_reached'] in (0, 1, 2)
    assert 0.1 < out['hand_final_m'] < 0.6


@pytest.mark.parametrize('args,text', [
    (['--windings', '3', '--H-ref', '0.3'], 'argument --windings'),
    (['--windings', '1', '--H-ref', '0.9'], '--H-ref: 0.9 m is outside'),
    (['--windings', '1', '--H-ref', 'nan'], 'argument --H-ref'),
    (['--windings', '1', '--H-ref', '0.3', '--push-rad', '1,2'], 'argument --push-rad'),
    (['--windings', '1', '--H-ref', '0.3', '--push-at-s', '1'], '--push-at-s and --push-rad'),
    (['--windings', '1'], 'a target is needed'),
    (['--H-ref', '0.3'], 'a target is needed'),
    (['--H-ref', '0.3', '--windings', '1', '--start-bag', '/nonexistent'],
     '--start-bag: /nonexistent: no such bag'),
])
def test_bad_arguments_get_one_line_and_status_2(small_model, args, text):
    result = simulate('--model', str(small_model), *args)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and text in lines[0], result.stderr


def test_bad_model_file(tmp_path):
    (tmp_path / 'm.npz').write_bytes(b'not a model')
    result = simulate('--model', str(tmp_path / 'm.npz'), '--windings', '1', '--H-ref', '0.3')
    assert result.returncode == 2 and result.stderr.count('\n') == 1
    assert 'm.npz' in result.stderr


def test_a_dry_run_of_the_planners_own_files_from_a_bags_first_frame(small_model, tmp_path):
    """The planner's parameter files (later ones winning, the flags over both) and the right
    arm's first recorded pose in a bag: what the planner would do from the user's own start
    (issue 37, item 4). The node-only parameters are named, not silently dropped; a name the
    planner does not have is refused."""
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio
    first = tmp_path / 'first.yaml'
    first.write_text(f'planner:\n  ros__parameters:\n    model: {small_model}\n'
                     '    windings: 1\n    H_ref: 0.40\n    command_interface: baxter\n')
    second = tmp_path / 'second.yaml'
    second.write_text('planner:\n  ros__parameters:\n    H_ref: 0.25\n')
    bag = REPO / 'bags' / 'demo_03'
    result = simulate('--params-file', str(first), str(second), '--start-bag', str(bag),
                      '--seconds', '1', '--json')
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert out['H_ref_m'] == 0.25 and out['windings_wanted'] == 1
    assert out['model'] == str(small_model)
    want = bagio.read_joint_states(bag, RIGHT_ARM).position[0]
    assert out['start_right'] == pytest.approx(list(want), abs=0)
    assert 'command_interface' in result.stderr
    result = simulate('--params-file', str(first), '--H-ref', '0.30', '--seconds', '1',
                      '--json')
    assert json.loads(result.stdout)['H_ref_m'] == 0.30
    bad = tmp_path / 'bad.yaml'
    bad.write_text('planner:\n  ros__parameters:\n    wref: 2.2\n')
    result = simulate('--params-file', str(bad))
    assert result.returncode == 2 and "not planner parameters: ['wref']" in result.stderr
