"""Bad parameters and files: one line naming the parameter or file, non-zero exit."""
import pytest

from klwind_ros.data import bagio

from conftest import make_source_bag, run_node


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
