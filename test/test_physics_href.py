"""The H_ref sweep in physics, reduced (issue 29, deliver 5; ``bench/href_sweep.py MODEL`` is the
whole one, docs/results.md): the planner on a model of demonstrations wound at their own hand
distance (bags/physics_by_hand/), in the physics world that model carries (80 nodes / 0.5 ms),
winds once at an H_ref between the demonstrations' and holds it while it winds."""
import json

import numpy as np
import pytest

pytest.importorskip('mujoco', reason='the physics world needs mujoco (tools/requirements.txt)')

from conftest import REPO  # noqa: E402

BAGS = REPO / 'bags' / 'physics_by_hand'
#: three once-wound members at 0.276, 0.288 and 0.340 m: a model trained in seconds
MEMBERS = ('demo_01', 'demo_02', 'demo_03')


@pytest.fixture(scope='module')
def small_model(tmp_path_factory):
    """1,500 states of three once-wound members (about 8 s to train)."""
    from klwind_ros.data import model_file
    from klwind_ros.data.training import TrainerConfig, train
    model = train([BAGS / n for n in MEMBERS], TrainerConfig(states=1500),
                  log=lambda line: None)
    path = tmp_path_factory.mktemp('by_hand_model') / 'model.npz'
    model_file.save(model, path)
    return model_file.load(path)


def test_the_small_model_is_of_the_finer_band_and_its_members_hands():
    manifest = json.loads((BAGS / 'demos.json').read_text())
    homes = {d['name']: d['params']['hand_m'] for d in manifest['demos']}
    assert [round(homes[n], 3) for n in MEMBERS] == [0.276, 0.288, 0.34]


@pytest.mark.parametrize('hand_ref', [0.31, pytest.param(0.33, marks=pytest.mark.xfail(
    strict=True, reason='a measured miss (docs/results.md): from 0.276 m the planner winds on '
    'its way up, the GLI halfway at 6.9 s with the hand at 0.305 m, 2.5 cm short'))])
def test_the_planner_winds_once_at_an_h_ref_between_the_demonstrations(small_model, hand_ref):
    """From the first member's start (0.276 m), the model's own profile and physics (its
    header: 80 nodes): the band's GLI ends within 0.15 of the one-winding level, no event but
    slip, the hand ends within 1 cm of H_ref and stays within 1.5 cm of it (RMSE) from when it
    first gets there; and **the winding happens at H_ref**: when the GLI passes halfway from
    hooked to wound, the hand is within 2 cm of H_ref, no demonstration's own hand distance (a
    planner that winds where a demonstration did and moves afterwards fails here: 0.31 and
    0.33 m are 2.2 and 1.0 cm from the nearest and it would wind at 0.288 or 0.340)."""
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.simulation import run_model
    from klwind_ros.data import bagio
    from klwind_ros.core.robot.joints import RIGHT_ARM
    profile = small_model.profile
    assert (profile.physics.nodes, profile.physics.timestep_s) == (80, 0.0005)
    config = PlannerConfig(**{**profile.planner, 'windings': 1, 'H_ref': hand_ref}).scaled_to(
        float(small_model.header['rate_hz']))
    start = bagio.read_joint_states(BAGS / MEMBERS[0], RIGHT_ARM).position[0]
    run, ctrl = run_model(small_model, config, 20.0, 'physics', start_right=start,
                          physics=profile.physics)
    levels = small_model.levels
    assert abs(run.gli[-1] - levels['single']) <= 0.15, run.gli[-1]
    assert not {e for _, e in run.events} - {'slip'}
    hand = np.asarray(run.hand_m)
    assert abs(np.median(hand[-100:]) - hand_ref) <= 0.01
    near = np.flatnonzero(np.abs(hand - hand_ref) <= 0.01)
    assert len(near) and np.sqrt(np.mean((hand[near[0]:] - hand_ref) ** 2)) <= 0.015
    half = 0.5 * (levels['hooked'] + levels['single'])
    crossing = int(np.flatnonzero(run.gli > half)[0])
    assert abs(hand[crossing] - hand_ref) <= 0.02, (run.t_s[crossing], hand[crossing])
