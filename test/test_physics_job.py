"""The main job's physics measures: the band tension during the winding (issue 29, deliver 4:
the force H_ref sets) and the band each model's cases run in."""
import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from klwind_ros.core.band.physics import Resolution
from klwind_ros.job.cases import winding_tension


def test_the_tension_while_winding_stops_where_the_gli_reaches_its_end():
    # wound from 0.85 to 1.85 over 2-6 s; 1 N while winding, 4 N once wound (the hand pulls
    # the wound band to its H_ref): a whole-run median or the final value would say 4 N
    t = np.linspace(0.0, 20.0, 2001)
    gli = np.interp(t, [0.0, 2.0, 6.0, 20.0], [0.85, 0.85, 1.85, 1.85])
    tension = np.where(t < 6.0, 1.0, 4.0)
    tension[300] = 2.5                       # a peak during the winding: the max sees it
    median, top = winding_tension(t, gli, t, tension)
    assert median == pytest.approx(1.0) and top == pytest.approx(2.5)
    # the end is where the GLI first comes within 0.15 of its last value (t = 5.4 s)
    tension2 = np.where(t < 5.3, 1.0, 9.0)
    assert winding_tension(t, gli, t, tension2)[1] == pytest.approx(9.0)
    tension3 = np.where(t < 5.5, 1.0, 9.0)
    assert winding_tension(t, gli, t, tension3)[1] == pytest.approx(1.0)


def test_a_run_that_did_not_wind_is_measured_over_the_whole_run():
    t = np.linspace(0.0, 10.0, 101)
    gli = 0.85 + 0.1 * np.sin(t)             # hooked throughout: no end of a winding
    tension = np.linspace(1.0, 3.0, 101)
    median, top = winding_tension(t, gli, t, tension)
    assert median == pytest.approx(2.0) and top == pytest.approx(3.0)
    assert winding_tension(t, gli, t[:0], tension[:0]) == (None, None)


def test_each_model_runs_in_the_band_of_its_demonstrations(tmp_path):
    from klwind_ros.job.main_job import Job
    job = Job(tmp_path, 7, 20.0, 100, 'physics')
    world = job.profile.physics()
    assert job.world_params['band_resolution'] == Resolution.of(world).text == '80@0.5'

    def model(physics):
        return SimpleNamespace(profile=SimpleNamespace(physics=physics))
    # a model of the earlier 48-node set runs at 48 nodes / 1 ms, its own band
    coarse = Resolution(48, 1e-3).apply(world)
    assert job.model_world(model(coarse))['band_resolution'] == '48@1'
    assert job.model_world(model(world))['band_resolution'] == '80@0.5'
    assert 'band_resolution' in job.model_world(model(None))     # the cross-world row
    # a model made in another world than the mock can build: refused, naming what differs
    with pytest.raises(ValueError, match='friction'):
        job.model_world(model(dataclasses.replace(world, friction=1.2)))


def test_a_physics_case_starts_as_the_demonstration_nearest_its_h_ref(tmp_path):
    """Each physics demonstration starts hooked at its own hand distance (0.20 to 0.37 m):
    a case starts at the first pose of the one whose start is nearest H_ref, measured here
    from the bags' own joints; the kinematic world's cases all start at its first."""
    from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM
    from klwind_ros.data import bagio
    from klwind_ros.job.main_job import Job
    job = Job(tmp_path, 7, 20.0, 100, 'physics')
    bags = job.profile.demo_bags()
    starts = {}
    for bag in bags:
        right = bagio.read_joint_states(bag, RIGHT_ARM).position[0]
        left = bagio.read_joint_states(bag, LEFT_ARM).position[0]
        starts[job.kin.hand_distance(right, left)] = right
    for hand_ref in (0.20, 0.30, 0.35):
        got = np.asarray(job.case_start(bags, hand_ref))
        near = min(starts, key=lambda h: abs(h - hand_ref))
        assert np.array_equal(got, starts[near]) and abs(near - hand_ref) < 0.02
    assert not np.array_equal(job.case_start(bags, 0.20), job.case_start(bags, 0.35))
    kinematic = Job(tmp_path / 'k', 7, 13.0, 100, 'kinematic')
    first = bagio.read_joint_states(kinematic.profile.demo_bags()[0], RIGHT_ARM).position[0]
    for hand_ref in (0.20, 0.45):
        assert np.array_equal(kinematic.case_start(kinematic.profile.demo_bags(), hand_ref),
                              first)
