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
    (['--windings', '1'], 'required: --H-ref'),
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
