"""Bad parameters and files: one line naming the parameter or file, non-zero exit."""
import subprocess
import sys

import numpy as np
import pytest

from klwind_ros.data import bagio

from conftest import REPO, make_source_bag, run_node


def _one_error_line(result):
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith('error: '), result.stderr
    return lines[0]


def test_unknown_mode(tmp_path):
    line = _one_error_line(run_node('mock_baxter', {'mode': 'dance'}, tmp_path))
    assert 'parameter mode' in line and 'dance' in line


def test_missing_bag(tmp_path):
    line = _one_error_line(run_node('mock_baxter', {'mode': 'replay',
                                                    'bag': str(tmp_path / 'nope')}, tmp_path))
    assert 'parameter bag' in line and str(tmp_path / 'nope') in line and 'no such bag' in line


def test_replay_without_bag(tmp_path):
    line = _one_error_line(run_node('mock_baxter', {'mode': 'replay'}, tmp_path))
    assert 'parameter bag: required' in line


def test_bag_without_joint_states(tmp_path):
    with bagio.BagWriter(tmp_path / 'chatter') as bag:
        bag.add_topic('/chatter', 'std_msgs/msg/String')
        bag.write('/chatter', 1, bagio.typestore().types['std_msgs/msg/String'](data='hi'))
    line = _one_error_line(run_node('mock_baxter', {'mode': 'replay',
                                                    'bag': str(tmp_path / 'chatter')}, tmp_path))
    assert 'parameter bag' in line and 'no /robot/joint_states messages' in line


def test_file_that_is_not_a_bag(tmp_path):
    (tmp_path / 'x.mcap').write_bytes(b'garbage')
    line = _one_error_line(run_node('mock_baxter', {'mode': 'replay',
                                                    'bag': str(tmp_path / 'x.mcap')}, tmp_path))
    assert 'x.mcap' in line


@pytest.mark.parametrize('param,value', [('publish_rate_hz', -5.0), ('publish_rate_hz', 5000),
                                         ('velocity_scale', 0), ('time_constant_s', -1)])
def test_bad_servo_numbers(tmp_path, param, value):
    line = _one_error_line(run_node('mock_baxter', {'mode': 'servo', param: value}, tmp_path))
    assert f'parameter {param}' in line


def test_negative_replay_rate(tmp_path):
    make_source_bag(tmp_path / 'src', n=5)
    line = _one_error_line(run_node('mock_baxter', {'mode': 'replay', 'bag': str(tmp_path / 'src'),
                                                    'rate_factor': -1.0}, tmp_path))
    assert 'parameter rate_factor' in line


def test_initial_pose_of_wrong_length(tmp_path):
    line = _one_error_line(run_node('mock_baxter', {'initial_right': [0.0, 1.0]}, tmp_path))
    assert 'parameter initial_right' in line


def test_integers_are_accepted_for_float_parameters(nodes, tmp_path):
    mock = nodes('mock_baxter', {'mode': 'servo', 'publish_rate_hz': 50,
                                 'initial_right': [0, -1, 0, 1, 0, 1, 0]})
    assert mock.wait_for_output('servo mode: 50 Hz')


def test_recorder_bad_qos_and_output(tmp_path):
    line = _one_error_line(run_node('recorder', {'qos_reliability': 'sometimes'}, tmp_path))
    assert 'parameter qos_reliability' in line
    (tmp_path / 'file').write_text('x')
    line = _one_error_line(run_node('recorder', {'output_dir': str(tmp_path / 'file')}, tmp_path))
    assert 'parameter output_dir' in line


def test_bag_tool_errors(tmp_path):
    import subprocess
    import sys
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.bag_tool', 'summary',
                             str(tmp_path / 'nope')], capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.strip() == f'error: {tmp_path / "nope"}: no such bag'


def test_bag_tool_score_names_what_it_cannot_score(tmp_path):
    """A missing bag, a file that is no model: one line each, exit 2 (1 is a run that missed
    its targets)."""
    import subprocess
    import sys

    from conftest import make_source_bag

    def score(bag, *extra):
        return subprocess.run([sys.executable, '-m', 'klwind_ros.bag_tool', 'score', str(bag),
                               '--windings', '1', '--H-ref', '0.30', *extra],
                              capture_output=True, text=True, timeout=120)
    result = score(tmp_path / 'nope', '--model', str(tmp_path / 'model.npz'))
    assert result.returncode == 2 and result.stderr.strip().count('\n') == 0
    assert 'no such model file' in result.stderr or 'no such bag' in result.stderr
    bag = tmp_path / 'states'
    make_source_bag(bag, n=50)
    (tmp_path / 'model.npz').write_bytes(b'not a model')
    result = score(bag, '--model', str(tmp_path / 'model.npz'))
    assert result.returncode == 2 and 'not a klwind_ros model file' in result.stderr


def test_bag_tool_score_of_a_recording_without_commands(small_model, tmp_path):
    """A bag the planner did not run in (a demonstration): one line, exit 2, not a score."""
    import subprocess
    import sys

    from conftest import make_source_bag
    bag = tmp_path / 'states'
    make_source_bag(bag, n=50)
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.bag_tool', 'score', str(bag),
                             '--windings', '1', '--H-ref', '0.30', '--model', str(small_model)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip() == f'error: {bag}: the planner published no command'


@pytest.mark.parametrize('name', ['../escaped', 'a/b', '..', '/tmp/abs'])
def test_recorder_bag_name_cannot_escape_output_dir(tmp_path, name):
    line = _one_error_line(run_node('recorder', {'output_dir': str(tmp_path / 'out'),
                                                 'bag_name': name}, tmp_path))
    assert 'parameter bag_name' in line and 'plain name' in line
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())


@pytest.mark.parametrize('name,words', [('a' * 300, '300 bytes long, more than 200'),
                                        ('é' * 120, '240 bytes long, more than 200')])
def test_recorder_bag_name_too_long_or_odd_is_one_line(tmp_path, name, words):
    line = _one_error_line(run_node('recorder', {'output_dir': str(tmp_path / 'out'),
                                                 'bag_name': name}, tmp_path))
    assert 'parameter bag_name' in line and words in line


@pytest.mark.parametrize('module', ['recorder', 'planner', 'mock_baxter'])
def test_a_missing_params_file_is_one_line(tmp_path, module):
    """rcl refuses the command line before any node exists: our one line names the file
    (rcl prints its own '[ERROR] ... Failed to parse global arguments' before it)."""
    import subprocess
    import sys
    missing = tmp_path / 'nope.yaml'
    result = subprocess.run([sys.executable, '-m', f'klwind_ros.{module}', '--ros-args',
                             '--params-file', str(missing)], capture_output=True, text=True,
                            cwd=tmp_path, timeout=60)
    assert result.returncode == 2, result.stderr
    ours = [line for line in result.stderr.splitlines() if line.startswith('error: ')]
    assert len(ours) == 1 and str(missing) in ours[0], result.stderr
    assert 'Traceback' not in result.stderr
    assert not (tmp_path / 'escaped').exists()


def test_bag_tool_recover_refuses_a_file_that_is_not_mcap(tmp_path):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(np.random.default_rng(0).bytes(5000))
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.bag_tool', 'recover',
                             str(junk)], capture_output=True, text=True, cwd=tmp_path,
                            timeout=60)
    assert result.returncode == 2 and 'not an MCAP file' in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ['junk.mcap']      # nothing written


def test_bag_tool_summary_of_a_torn_bag_fails_and_says_recover(tmp_path):
    import shutil
    bag = tmp_path / 'torn'
    shutil.copytree(REPO / 'bags' / 'demo_00', bag)
    mcap = bag / 'demo_00.mcap'
    mcap.write_bytes(mcap.read_bytes()[:mcap.stat().st_size // 2])
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.bag_tool', 'summary', str(bag)],
                            capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert result.returncode == 2 and 'bag_tool recover' in result.stderr
    assert result.stderr.count('\n') == 1


def test_model_files_follow_the_umask(small_model, tmp_path):
    import os

    from klwind_ros.data import model_file
    old = os.umask(0o022)
    try:
        path = model_file.save(model_file.load(small_model), tmp_path / 'm.npz')
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o644


def _model_variants(src, out):
    """Broken copies of a good model file: name -> (path, words the error must contain)."""
    import json
    data = dict(np.load(src, allow_pickle=False))
    header = json.loads(str(data['header']))
    raw = src.read_bytes()
    files = {}

    def write(name, arrays=None, blob=None, words=''):
        path = out / f'{name}.npz'
        if blob is not None:
            path.write_bytes(blob)
        else:
            np.savez(path, **arrays)
        files[name] = (path, words)

    def with_header(name, words, **changes):
        h = dict(header)
        for key, value in changes.items():
            h.pop(key) if value is None else h.__setitem__(key, value)
        write(name, dict(data, header=np.array(json.dumps(h))), words=words)

    write('truncated', blob=raw[:len(raw) // 2], words='not a klwind_ros model file')
    write('empty', blob=b'', words='not a klwind_ros model file')
    write('random', blob=np.random.default_rng(0).bytes(4000), words='not a klwind_ros model')
    with_header('no_rate', 'rate_hz', rate_hz=None)
    with_header('rate_text', 'rate_hz', rate_hz='fast')
    with_header('rate_negative', 'rate_hz', rate_hz=-5)
    with_header('no_levels', 'gli_levels', gli_levels=None)
    with_header('levels_text', 'gli_levels', gli_levels={'hooked': 'x', 'single': 2,
                                                         'double': 3})
    with_header('bad_scene', 'scene', scene={'rod_length_m': -1})
    with_header('future_version', 'version 9', version=9)
    for shape, value in (('list', [1, 2]), ('string', 'model'), ('number', 3)):
        write(f'header_{shape}', dict(data, header=np.array(json.dumps(value))),
              words=f'the header is a JSON {type(value).__name__}')
    write('bad_indices', dict(data, transmat_indices=data['transmat_indices'] + 10 ** 4),
          words='transition indices')
    write('bad_indptr', dict(data, transmat_indptr=data['transmat_indptr'][:-3]),
          words='index arrays')
    write('bad_rows', dict(data, transmat_data=data['transmat_data'] * 2), words='sum to 1')
    write('nan_gli', dict(data, state_gli=data['state_gli'] * np.nan), words='state_gli')
    return files


def test_every_broken_model_file_is_one_line(small_model, tmp_path):
    """trainer --inspect, and simulate, on each: one line naming the file, status 2."""
    for name, (path, words) in _model_variants(small_model, tmp_path).items():
        for cmd in (['klwind_ros.trainer', '--inspect', str(path)],
                    ['klwind_ros.simulate', '--model', str(path), '--windings', '1',
                     '--H-ref', '0.3']):
            result = subprocess.run([sys.executable, '-m', *cmd], capture_output=True,
                                    text=True, cwd=tmp_path, timeout=120)
            lines = result.stderr.strip().splitlines()
            assert result.returncode == 2 and len(lines) == 1, (name, cmd, result.stderr)
            assert path.name in lines[0] and words in lines[0], (name, lines[0])


def test_the_planner_refuses_a_broken_model_in_one_line(small_model, tmp_path):
    path, _ = _model_variants(small_model, tmp_path)['bad_indices']
    line = _one_error_line(run_node('planner', {'model': str(path)}, tmp_path))
    assert 'parameter model' in line and 'transition indices' in line


def test_a_cached_default_model_that_does_not_load_is_built_again(small_model, tmp_path,
                                                                 monkeypatch):
    """A truncated cache file (a full disk, a killed copy) is replaced, with a log line,
    instead of failing every later start. The training is replaced by a copy of a small
    model: what is tested is the cache's handling, not the training."""
    import shutil

    from klwind_ros.data import default_model as dm
    from klwind_ros.data import model_file
    monkeypatch.setenv('KLWIND_CACHE_DIR', str(tmp_path / 'cache'))
    small = model_file.load(small_model)
    trained = []
    monkeypatch.setattr(dm, 'train', lambda bags, config, log: trained.append(1) or small)
    key = dm.cache_key(dm.shipped_bags(), dm.TrainerConfig())
    path = dm.cache_dir() / f'default_model_{key}.npz'
    path.parent.mkdir(parents=True)
    shutil.copy(small_model, path)
    path.write_bytes(path.read_bytes()[:1000])                      # truncated
    lines = []
    model, got = dm.default_model(log=lines.append)
    assert got == path and trained == [1] and model.n_states == small.n_states
    assert any('does not load' in line and 'building it again' in line for line in lines)
    model_file.load(path)                                           # whole again
    lines.clear()
    dm.default_model(log=lines.append)                              # and now simply loaded
    assert trained == [1] and lines == []


def test_a_planner_params_file_with_a_bad_value_is_one_line(small_model, tmp_path):
    """A params file goes through the same checks as -p: a wrong type or a value out of range
    is one line naming the parameter, status 2."""
    import subprocess
    import sys
    for line, words in (('w_ref: high', 'parameter w_ref: expected a number'),
                        ('velocity_scale: 3.0', 'parameter velocity_scale'),
                        ('servo_lag_s: .nan', 'parameter servo_lag_s')):
        params = tmp_path / 'p.yaml'
        params.write_text(f'planner:\n  ros__parameters:\n    model: {small_model}\n'
                          f'    {line}\n')
        result = subprocess.run([sys.executable, '-m', 'klwind_ros.planner', '--ros-args',
                                 '--params-file', str(params)], capture_output=True, text=True,
                                cwd=tmp_path, timeout=60)
        assert words in _one_error_line(result), result.stderr


@pytest.mark.parametrize('interface', ['float64_array', 'trajectory'])
def test_the_default_model_does_not_command_a_real_robot(tmp_path, interface):
    """The real-robot interfaces with no model named: one line saying why, status 2, before
    any model is built or loaded (the joint_state interface, the mock's, keeps the default)."""
    line = _one_error_line(run_node('planner', {'command_interface': interface}, tmp_path))
    assert 'parameter model: none given' in line and f'command_interface {interface}' in line


@pytest.mark.parametrize('params,words', [
    ({'start': 'wound3'}, "parameter start: 'wound3' is not one of"),
    ({'point_deg': 70.0}, 'parameter point_deg 70.0 must be below level_deg'),
    ({'roll_deg': 'far'}, 'parameter roll_deg: expected a number'),
    ({'vertices': 3}, 'parameter vertices'),
    ({'scene_file': '/nonexistent/scene.yaml'}, 'parameter scene_file: /nonexistent/scene.yaml'),
    ({'physics_file': '/nonexistent/tool.yaml'},
     'parameter physics_file: /nonexistent/tool.yaml'),
])
def test_band_estimator_bad_parameters_are_one_line(tmp_path, params, words):
    line = _one_error_line(run_node('band_estimator', params, tmp_path))
    assert words in line, line
