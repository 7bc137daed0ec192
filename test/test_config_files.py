"""The settings files' doors (issue 31): scene, physics and plunge files, each field checked
on load for its type, finiteness and range, one line naming the file and the field."""
import numpy as np
import pytest

from klwind_ros.core.band.physics import load_physics
from klwind_ros.core.band.scene import load_scene
from klwind_ros.teach.plunge import load_winding

from conftest import REPO, run_node

SCENE = (REPO / 'config' / 'scene.yaml').read_text()
PLUNGE = (REPO / 'config' / 'plunge.yaml').read_text()


def _scene_with(field_line: str) -> str:
    """config/scene.yaml with one scene field's line replaced (or added)."""
    key = field_line.split(':')[0]
    lines = [line for line in SCENE.splitlines() if not line.startswith(f'  {key}:')]
    out = []
    for line in lines:
        out.append(line)
        if line.startswith('scene:'):
            out.append(f'  {field_line}')
    return '\n'.join(out) + '\n'


SCENE_CASES = [
    ('- 1\n- 2\n', 'the file is a YAML list'),
    ('[]\n', 'the file is a YAML list'),
    ('scene: []\n', 'scene: is a YAML list'),
    ('scene: 3\n', 'scene: is a YAML int'),
    (_scene_with('rod_segments: 7.5'), 'rod_segments must be a whole number'),
    (_scene_with('rod_radius_m: .nan'), 'rod_radius_m must be a finite number'),
    (_scene_with('rod_length_m: .inf'), 'rod_length_m must be a finite number'),
    (_scene_with('rod_length_m: long'), 'rod_length_m must be a finite number'),
    (_scene_with('hook_turns: true'), 'hook_turns must be a finite number'),
    (_scene_with('middle_offset_m: [0.0, 0.0]'), 'middle_offset_m must be [x, y, z]'),
    (_scene_with('rod_direction: 5'), 'rod_direction must be [x, y, z]'),
    ('scene:\n  tool_vertices_m: [[0, 0, .nan]]\n', 'tool_vertices_m must be one or more'),
]


@pytest.mark.parametrize('text,words', SCENE_CASES)
def test_a_bad_scene_file_names_the_file_and_the_field(tmp_path, text, words):
    path = tmp_path / 'scene.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=f'^{path}: .*{words}'.replace('[', r'\[')):
        load_scene(path)


def _physics_with(line: str) -> str:
    return SCENE + f'  {line}\n'


PHYSICS_CASES = [
    (SCENE.split('physics:')[0] + 'physics: []\n', 'physics: is a YAML list'),
    (_physics_with('timestep_s: 1.0e-7'), 'timestep_s: 1e-07 s is too short'),
    (_physics_with('nodes: 48.5'), 'nodes: an integer'),
    (_physics_with('nodes: 400\n  timestep_s: 0.0005'), 'nodes, timestep_s: 400 nodes every'),
    (_physics_with('friction: .nan'), 'friction: must be a finite number'),
    (_physics_with('friction: true'), 'friction: must be a finite number'),
    (_physics_with('peg_axis: 5'), 'peg_axis: a 3-vector'),
    (_physics_with('head_size_m: [a, b, c]'), 'head_size_m: 3 sizes'),
]


@pytest.mark.parametrize('text,words', PHYSICS_CASES)
def test_a_bad_physics_section_names_the_file_and_the_setting(tmp_path, text, words):
    path = tmp_path / 'scene.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=f'^{path}: .*{words}'.replace('[', r'\[')):
        load_physics(path)


PLUNGE_CASES = [
    ('- a\n', 'the file is a YAML list'),
    (PLUNGE.replace('plunge:\n', 'plunge: []\nunused:\n', 1), 'plunge: is a YAML list'),
    (PLUNGE + 'valve: 3\n', 'valve: is a YAML int'),
    (PLUNGE.replace('  hand_m: 0.30', '  hand_m: true', 1), 'plunge hand_m: a finite'),
]


@pytest.mark.parametrize('text,words', PLUNGE_CASES)
def test_a_bad_plunge_file_names_the_file_and_the_section(tmp_path, text, words):
    path = tmp_path / 'plunge.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=f'^{path}: .*{words}'):
        load_winding(path, REPO / 'config' / 'scene.yaml')


def test_the_shipped_files_still_load():
    load_scene(REPO / 'config' / 'scene.yaml')
    load_physics(REPO / 'config' / 'scene.yaml', REPO / 'config' / 'plunge.yaml')
    load_winding(REPO / 'config' / 'plunge.yaml', REPO / 'config' / 'scene.yaml')


@pytest.mark.parametrize('param,text,words', [
    ('scene_file', '[]\n', 'the file is a YAML list'),
    ('scene_file', _scene_with('rod_radius_m: .nan'), 'rod_radius_m must be a finite'),
    ('physics_file', 'physics:\n  timestep_s: 1.0e-7\n', 'timestep_s: 1e-07 s is too short'),
    ('physics_file', 'physics: [1]\n', 'physics: is a YAML list'),
])
def test_mock_baxter_refuses_them_in_one_line(tmp_path, param, text, words):
    """The node: one line naming the parameter and the file, status 2, and it stops (a time
    step of 1e-7 s hung it where no SIGINT reached it)."""
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    result = run_node('mock_baxter', {'world': 'physics', param: str(path)}, tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert param in lines[0] and str(path) in lines[0] and words in lines[0], lines[0]
    assert np.isfinite(result.returncode)


def test_mock_baxter_says_when_its_physics_world_runs_slower_than_real_time(nodes, tmp_path):
    """A band of 96 nodes at a 0.2 ms step computes far slower than the time it simulates:
    the mock says so (it slowed down without a word, and its joint states came late)."""
    path = tmp_path / 'slow.yaml'
    path.write_text('physics:\n  nodes: 96\n  timestep_s: 0.0002\n')
    mock = nodes('mock_baxter', {'mode': 'servo', 'world': 'physics', 'physics_file': str(path)})
    assert mock.wait_for_output('slower than real time', 90), mock.output
