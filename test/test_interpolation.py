"""Demonstrations interpolated between neighbouring branches (klwind_ros.data.interpolation):
the blends are checked in the winding world, and with them the planner ends between the
demonstrated hand distances where the shipped model ends on a demonstration."""
from pathlib import Path

import numpy as np
import pytest

from klwind_ros.core.band.scene import load_scene
from klwind_ros.core.control.config import PlannerConfig
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.core.simulation import run_model
from klwind_ros.files import config_path, load_poses
from klwind_ros.data.interpolation import end_hand_distance, interpolate, landmarks
from klwind_ros.data.training import TrainerConfig, train
from klwind_ros.data.training_data import load_demo, winding_levels

BAGS = sorted((Path(__file__).resolve().parents[1] / 'bags').glob('demo_*'))


@pytest.fixture(scope='module')
def scene():
    return load_scene(config_path('scene.yaml')), BaxterKinematics()


def test_a_blend_winds_between_its_parents(scene):
    """demo_06 and demo_07 wind at 0.39 and 0.42 m; their midpoint blend, replayed in the
    winding world, winds twice with no event at a hand distance strictly between them."""
    geom, kin = scene
    demos = [load_demo(b, 100.0, geom, kin) for b in BAGS[6:8]]
    levels = winding_levels(demos)
    for d in demos:
        assert np.all(np.diff(landmarks(d, levels)) >= 0)
    blend, = interpolate(demos, 1, levels, geom, kin, np.asarray(load_poses()['left_hold']))
    lo, hi = sorted(end_hand_distance(d) for d in demos)
    assert blend.demo is not None and blend.events == 0
    assert abs(blend.end_gli - levels['double']) < 0.1
    assert lo + 0.005 < blend.end_hand_m < hi - 0.005
    assert blend.demo.gli[0] == pytest.approx(levels['hooked'], abs=0.05)


def test_with_blends_the_planner_ends_between_the_demonstrations():
    """H_ref 0.39 m lies between demo_06 (0.388) and demo_07 (0.418). Trained with two blends
    per pair, the planner ends within 1.5 cm of 0.39 m, two windings, hand-distance RMSE under
    3 cm. (The model without blends ended at 0.448 m here until the demonstrations were
    recorded again with their band samples on the 10 ms grid, 2026-12-17: it now ends at
    0.388 m too, so this no longer shows what the blends add; bench/href_sweep.py measures
    that over the range.)"""
    config = PlannerConfig(windings=2, H_ref=0.39)
    blended = train(BAGS, TrainerConfig(interpolate=2), log=lambda line: None)
    assert len(blended.header['data']) > len(BAGS) + 10
    run, ctrl = run_model(blended, config)
    after = float(np.median(run.hand_m[-300:]))
    assert abs(after - 0.39) < 0.015
    assert run.windings(blended.levels) == 2 and run.hand_rmse_m(0.39) < 0.03
