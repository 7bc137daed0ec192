"""World profiles (issue 32, deliver 2): the trainer writes the world its bags were made in
into the model's header, and the planner node and simulate given only that model run its
world and settings; an explicit setting still wins; a file without a profile gets the default
one and says so."""
from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from klwind_ros.core.band.physics import physics_from_dict

from klwind_ros.data import model_file
from klwind_ros.data.profiles import load_profiles, model_profile

REPO = Path(__file__).resolve().parents[1]
PHYSICS_BAGS = [REPO / 'bags' / 'physics' / 'demo_00', REPO / 'bags' / 'physics' / 'demo_05']
KINEMATIC_BAG = REPO / 'bags' / 'demo_00'


def trainer(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'klwind_ros.trainer', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)


@pytest.fixture(scope='module')
def physics_model(tmp_path_factory):
    """40 states, one EM iteration, of one demonstration of each kind of the physics set."""
    path = tmp_path_factory.mktemp('profiles') / 'physics.npz'
    result = trainer(*PHYSICS_BAGS, '-o', path, '--states', 40, '--iterations', 1)
    assert result.returncode == 0, result.stderr
    return path


@pytest.fixture(scope='module')
def old_model(physics_model, tmp_path_factory):
    """The same model as a file written before profiles: its header has none."""
    model = model_file.load(physics_model)
    header = {k: v for k, v in model.header.items() if k != 'profile'}
    path = tmp_path_factory.mktemp('profiles_old') / 'old.npz'
    model_file.save(dataclasses.replace(model, header=header), path)
    return path


def test_the_trainer_writes_the_profile_of_the_world_its_bags_were_made_in(physics_model,
                                                                            tmp_path):
    header = model_file.load(physics_model).header['profile']
    manifest = json.loads((REPO / 'bags' / 'physics' / 'demos.json').read_text())
    planner = yaml.safe_load((REPO / 'config' / 'planner_physics.yaml').read_text())
    assert header['name'] == header['world'] == 'physics'
    # the physics the bags were made in (their manifest's), not whatever the config says now:
    # every setting the manifest names, as it names it; the header also spells out the
    # defaults of settings added since the bags were made (a soft section, off)
    assert {k: header['physics'][k] for k in manifest['physics']} == manifest['physics']
    assert physics_from_dict(header['physics'], 'header') == \
        physics_from_dict(manifest['physics'], 'manifest')
    assert header['physics']['soft_slats'] == 0
    assert header['planner'] == planner['planner']['ros__parameters']
    assert header['from'].endswith('bags/physics/demos.json')
    kinematic = tmp_path / 'kinematic.npz'
    result = trainer(KINEMATIC_BAG, '-o', kinematic, '--states', 30, '--iterations', 1)
    assert result.returncode == 0, result.stderr
    profile = model_file.load(kinematic).profile
    assert (profile.world, profile.physics, profile.planner, profile.note) == \
        ('kinematic', None, {}, None)


def test_the_trainer_takes_the_model_size_from_the_profile(tmp_path):
    """Without --states the physics profile's 6000 states: more than one bag's samples."""
    result = trainer(PHYSICS_BAGS[0], '-o', tmp_path / 'm.npz', '--iterations', 1)
    states = load_profiles()['physics'].states
    assert result.returncode == 2 and f'--states {states} is more than' in result.stderr, \
        result.stderr
    assert not (tmp_path / 'm.npz').exists()


def test_a_file_without_a_profile_gets_the_default_one_and_says_so(old_model):
    profile = model_file.load(old_model).profile
    assert profile.world == 'kinematic' and profile.planner == {}
    assert 'no world profile' in profile.note and str(old_model) not in profile.note


def test_a_profile_the_planner_cannot_run_is_refused_naming_the_file(physics_model, tmp_path):
    model = model_file.load(physics_model)
    for change, words in (({'planner': {'horizon': 1700, 'bogus': 1}}, 'not planner settings'),
                          ({'physics': {'nodes': 'many'}}, 'nodes'),
                          ({'world': 'moon'}, 'moon')):
        header = dict(model.header, profile={**model.header['profile'], **change})
        path = tmp_path / f'bad_{len(words)}.npz'
        model_file.save(dataclasses.replace(model, header=header), path)
        with pytest.raises(ValueError) as err:
            model_file.load(path)
        assert str(path) in str(err.value) and words in str(err.value), err.value
        with pytest.raises(ValueError):
            model_profile(header)


def simulate(*args):
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.simulate', *map(str, args),
                             '--json'], capture_output=True, text=True, timeout=300, cwd=REPO)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout), result.stderr


def test_simulate_given_only_a_physics_model_runs_its_world_and_settings(physics_model,
                                                                         old_model, tmp_path):
    """The run equals the core loop's with the profile's physics and settings given by hand,
    and differs from the kinematic world's and from the plain scene's physics; a params file
    still wins over the profile; an old file runs the default (kinematic) profile."""
    from klwind_ros.core.band.physics import Resolution
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.simulation import run_model
    from klwind_ros.data.profiles import world_profile
    args = ('--model', physics_model, '--windings', 1, '--H-ref', 0.30, '--seconds', 0.6)
    got, _ = simulate(*args)
    assert (got['world'], got['profile'], got['object_shape']) == ('physics', 'physics',
                                                                   'bladed')
    assert got['tension_final_n'] is not None            # a band with a tension: MuJoCo's
    model = model_file.load(physics_model)
    profile = world_profile('physics')
    config = PlannerConfig(**{**profile.planner_settings(), 'windings': 1, 'H_ref': 0.30})
    assert got['planner']['horizon'] == config.horizon == 1700
    start = np.asarray(got['start_right'])
    # the physics the bags were made in: the profile's object at the bags' band resolution
    # (bags/physics was made at 48 nodes / 1 ms, the profile's own set at 80 / 0.5 ms)
    made_in = Resolution.of(model.profile.physics).apply(profile.physics())
    assert made_in == model.profile.physics and made_in.nodes == 48
    run, _ = run_model(model, config, 0.6, 'physics', start_right=start, physics=made_in)
    assert abs(run.gli[-1] - got['gli_final']) < 1e-9
    assert abs(run.hand_m[-1] - got['hand_final_m']) < 1e-9
    plain, _ = run_model(model, config, 0.6, 'physics', start_right=start)   # scene.yaml's rod
    assert abs(plain.gli[-1] - got['gli_final']) > 1e-3
    kinematic, _ = simulate(*args, '--world', 'kinematic')
    assert kinematic['tension_final_n'] is None and kinematic['object_shape'] is None
    params = tmp_path / 'mine.yaml'
    params.write_text('planner:\n  ros__parameters:\n    horizon: 1200\n')
    mine, _ = simulate(*args, '--params-file', params)
    assert mine['planner']['horizon'] == 1200 and mine['planner']['lookahead'] == 5
    old, stderr = simulate('--model', old_model, *args[2:])
    assert old['world'] == 'kinematic' and old['planner']['horizon'] == \
        PlannerConfig().horizon
    assert 'no world profile' in stderr


@pytest.mark.parametrize('which', ['physics', 'explicit', 'old'])
def test_the_planner_node_takes_its_settings_from_the_models_profile(which, nodes, physics_model,
                                                                      old_model):
    """Started with only model:=M (and a target), over ROS: the horizon it solves is the
    profile's; -p horizon:=1200 wins; a file without a profile: the defaults, and a log line
    saying so."""
    from klwind_ros.core.control.config import PlannerConfig
    params = {'model': str(old_model if which == 'old' else physics_model), 'windings': 1,
              'H_ref': 0.30}
    if which == 'explicit':
        params['horizon'] = 1200
    planner = nodes('planner', params)
    horizon = {'physics': 1700, 'explicit': 1200, 'old': PlannerConfig().horizon}[which]
    assert planner.wait_for_output(f'T {horizon} ticks', timeout=60), planner.output
    if which == 'old':
        assert 'no world profile' in planner.output
    else:
        assert "the physics world profile's settings" in planner.output
        assert 'lookahead 5' in planner.output
