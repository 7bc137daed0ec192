"""The physics demonstrations in bags/physics/ (issue 16): taught by the physics teacher with
the plunge (half of them once, half twice with the valve and the second plunge), screened on
the physics band's events, recorded through mock_baxter (world physics) and the recorder,
regenerable from their seeds; and what the set means for the levels, the model file and the
planner."""
import dataclasses
import hashlib
import json
import os

import numpy as np
import pytest

from klwind_ros.core.band.levels import series_levels, set_levels
from klwind_ros.core.band.scene import load_scene
from klwind_ros.core.band.world import BandClock
from klwind_ros.core.robot.joints import RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.data import bagio
from klwind_ros.data.band_series import read_band_series
from klwind_ros.files import config_path, load_poses

from conftest import REPO

BAGS = REPO / 'bags' / 'physics'
MANIFEST = json.loads((BAGS / 'demos.json').read_text())
NAMES = [d['name'] for d in MANIFEST['demos']]
KIN = BaxterKinematics()
GEOM = load_scene(config_path('scene.yaml'))
LEFT = np.asarray(load_poses()['left_hold'])


@pytest.fixture(scope='module')
def recorded():
    """Per demo: the GLI series computed from the recorded band polygons."""
    return {name: read_band_series(BAGS / name, GEOM, KIN) for name in NAMES}


def test_the_physics_set_lists_ten_demos_with_their_checksums_and_world():
    assert len(NAMES) == 10 and MANIFEST['world'] == 'physics'
    assert MANIFEST['physics']['object_shape'] == 'bladed'
    assert [d['params']['turns'] for d in MANIFEST['demos']] == [1] * 5 + [2] * 5
    for entry in MANIFEST['demos']:
        mcap = next((BAGS / entry['name']).glob('*.mcap'))
        assert hashlib.sha256(mcap.read_bytes()).hexdigest() == entry['mcap_sha256']
        # screened on the physics band: nothing but the band sliding down to the collar
        assert set(entry['events']) <= {'slip'}


def test_each_recorded_physics_demo_winds_the_band_as_often_as_taught(recorded):
    """From the band polygons mock_baxter's physics world published, as recorded: hooked at
    the start, one or two windings (about +1 each) at the end, kept through the hold; the
    two-winding ones wound once first (a plateau of a second or more)."""
    for entry in MANIFEST['demos']:
        name, turns = entry['name'], entry['params']['turns']
        g, t = recorded[name].gli, recorded[name].t_s
        assert 0.7 < g[0] < 1.0, name
        assert turns - 0.3 < np.median(g[-50:]) - g[0] < turns + 0.3, name
        assert np.ptp(g[-50:]) < 0.1, name
        if turns == 2:
            once = (g > g[0] + 0.7) & (g < g[0] + 1.1)
            assert once.sum() * np.median(np.diff(t)) > 1.0, name


def test_the_physics_teacher_is_not_laid_out_for_a_grid(recorded):
    """Start poses differ (the teacher's hand where it happens to be), and the final hand
    distances spread over the range without sitting on the grid's values on purpose: every
    part of the range has one, each anywhere in its part."""
    from klwind_ros.teach.plunge_teacher import PhysicsTeacherSetup
    starts = np.array([KIN.gripper_poses(bagio.read_joint_states(BAGS / n, RIGHT_ARM)
                                         .position[0], LEFT)[0][:3, 3] for n in NAMES])
    spread = np.linalg.norm(starts - starts.mean(axis=0), axis=1)
    assert spread.max() > 0.005
    from klwind_ros.teach.plunge_teacher import hand_part
    lo, hi = PhysicsTeacherSetup().hand_range_m
    for turns in (1, 2):
        members = [j for j, d in enumerate(MANIFEST['demos']) if d['params']['turns'] == turns]
        final = [np.median(recorded[NAMES[j]].hand_distance_m[-50:]) for j in members]
        for j, h in zip(members, final):
            part = hand_part(j, len(NAMES))
            assert part[0] - 0.005 < h < part[1] + 0.005, (NAMES[j], h, part)
        assert min(final) < lo + 0.06 and max(final) > hi - 0.06


def test_the_screening_refuses_a_plunge_that_did_not_wind():
    """A first roll of 210 deg (past the plateau where it winds, 175 to 195 deg at this hand
    height: docs/physics_world.md) leaves the band twisted, not wound (GLI about 0.9), and
    the teacher's check says so. (The first two-winding teacher's seed 2 did that by its draws; since
    the rolls sit in their plateaus' middles no seed of the shipped set's does.)"""
    from klwind_ros.teach import plunge_teacher as pt
    from klwind_ros.teach.plunge import load_winding
    physics, winding = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
    winding = dataclasses.replace(winding, first=dataclasses.replace(winding.first,
                                                                     roll_deg=210.0))
    home = pt.home_pose(KIN, LEFT, np.asarray(load_poses()['start_right']))
    exact = dataclasses.replace(pt.PhysicsTeacherSetup(), start_noise_rad=0.0, param_noise=0.0)
    demo = pt.generate(0, GEOM, physics, winding, KIN, LEFT, home, (0.20, 0.46), exact)
    assert demo.gli[-1] < 1.2
    problems = pt.check(demo, KIN)
    assert any('not one winding' in p for p in problems)


def test_a_physics_demo_regenerates_from_its_seed_bit_for_bit(tmp_path):
    """Teacher -> physics screening -> source bag -> mock_baxter (world physics, the plunge's
    physics file) -> DDS -> recorder, for the first member: the same bytes as shipped, and
    (checked inside) every recorded band polygon the one the screening simulated."""
    from klwind_ros import demos
    entry = MANIFEST['demos'][0]
    # in this worker's own ROS domain (conftest), not the CLI's default private one
    code = demos.main(['--world', 'physics', '--out', str(tmp_path), '--count', '10',
                       '--only', '0', '--seed', str(entry['seed']),
                       '--domain-id', os.environ['ROS_DOMAIN_ID']])
    assert code == 0
    mcap = tmp_path / 'demo_00' / 'demo_00.mcap'
    assert hashlib.sha256(mcap.read_bytes()).hexdigest() == entry['mcap_sha256']


def test_a_band_clock_advances_at_the_first_sample_of_each_period():
    """The rule mock_baxter's replay and the physics teacher share: at 100 Hz samples and a
    100 Hz band every sample, at 1 kHz every tenth, and a late sample still counts."""
    clock = BandClock(0.01)
    assert all(clock.due(k * 10_000_000) for k in range(50))
    clock = BandClock(0.01)
    assert [k for k in range(100) if clock.due(k * 1_000_000)] == list(range(0, 100, 10))
    clock = BandClock(0.01)
    assert [clock.due(t) for t in (0, 9_999_999, 10_000_001, 15_000_000, 20_000_000)] == \
        [True, False, True, False, True]


def test_levels_of_a_series_that_winds_once():
    t = np.arange(1000) * 0.01
    once = np.where(t < 5, 0.85, 1.82)
    assert series_levels(t, once) == {'hooked': 0.85, 'single': 1.82, 'double': None}
    twice = np.select([t < 3, t < 6], [1.1, 2.1], 3.1)
    both = set_levels([(t, once), (t, twice)])
    assert both['double'] == 3.1 and both['single'] == pytest.approx((1.82 + 2.1) / 2)
    assert set_levels([(t, once)])['double'] is None


def test_a_demonstration_that_never_winds_gives_no_winding_level():
    """A 1-s demonstration whose GLI rises by 0.01 gives no "one winding" level a hair
    above the hooked one: alone it is refused, beside a winding one it is left out."""
    t = np.arange(100) * 0.01
    still = np.where(t < 0.5, 0.85, 0.86)
    assert series_levels(t, still) == {'hooked': 0.85, 'single': None, 'double': None}
    with pytest.raises(ValueError, match='single-winding level cannot be measured'):
        set_levels([(t, still)])
    t10 = np.arange(1000) * 0.01
    once = np.where(t10 < 5, 0.85, 1.82)
    assert set_levels([(t, still), (t10, once)])['single'] == 1.82


@pytest.fixture(scope='module')
def physics_model(tmp_path_factory):
    """A small model (60 states, 2 EM iterations) of three physics demonstrations."""
    from klwind_ros.data import model_file
    from klwind_ros.data.training import TrainerConfig, train
    model = train([BAGS / n for n in NAMES[:3]], TrainerConfig(states=60, iterations=2),
                  log=lambda line: None)
    path = tmp_path_factory.mktemp('physics_model') / 'model.npz'
    model_file.save(model, path)
    return model_file.load(path)


def test_a_one_winding_model_keeps_no_two_winding_level_and_the_planner_refuses_two(
        physics_model):
    """The model of the set's first three members (all wind once)."""
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.control.controller import Controller, describe_target, windings_at
    levels = physics_model.levels
    assert levels['double'] is None and levels['hooked'] < levels['single']
    one = dataclasses.replace(PlannerConfig(), windings=1, H_ref=0.30, horizon=200)
    ctrl = Controller(physics_model, one)
    assert ctrl.w_ref_ == levels['single']
    with pytest.raises(ValueError, match='windings: 2.*wind once'):
        ctrl.retarget(dataclasses.replace(one, windings=2))
    assert ctrl.config.windings == 1                      # nothing changed
    assert windings_at(levels['single'] + 1.0, levels) == 2
    text, between = describe_target(levels['single'] + 1.0, levels)
    assert between and 'once' in text


@pytest.fixture(scope='module')
def physics_paper_model(tmp_path_factory):
    """The model the main job's --world physics trains: the trainer's defaults but its states
    (job.main_job.PHYSICS_STATES, 6000) on the ten physics demonstrations (about 1 min)."""
    from klwind_ros.data import model_file
    from klwind_ros.data.training import TrainerConfig, train
    from klwind_ros.job.main_job import PHYSICS_STATES
    model = train([BAGS / n for n in NAMES], TrainerConfig(states=PHYSICS_STATES),
                  log=lambda line: None)
    path = tmp_path_factory.mktemp('physics_paper_model') / 'model.npz'
    model_file.save(model, path)
    return model_file.load(path)


def physics_config(**changes):
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.data.profiles import world_profile
    settings = world_profile('physics').planner_settings()
    return dataclasses.replace(PlannerConfig(), **{**settings, **changes})


def test_the_planner_winds_the_physics_band_once_in_closed_loop(physics_paper_model):
    """The reduced physics closed loop (issue 16): the planner with config/planner_physics.yaml
    on the physics demonstrations' model, the mock's arm, the physics band of
    config/plunge.yaml, one winding at H_ref 0.30 m from the first demonstration's start.
    Judged on the physics band: its GLI ends within 0.15 of the one-winding level, with no
    compatibility event (slack, contact loss, off the object, collision), every command
    within the URDF limits; and the arm really did the winding (it left its start by more
    than 0.5 rad at the wrist roll and came back level). And it winds early, with a third of
    the 17 s horizon to spare, and stays wound: H_ref is the start's own hand distance here,
    and with the GLI cost only at the end the policy held the arm still for 7 s and wound at
    14.8 s, where any lag costs the winding (it did over DDS; docs/findings.md, "The late plunge"). After the
    winding the hand ends within 1 cm of H_ref."""
    from klwind_ros.core.simulation import run_model
    from klwind_ros.teach.plunge import load_plunge
    physics, _ = load_plunge(config_path('plunge.yaml'), config_path('scene.yaml'))
    start = bagio.read_joint_states(BAGS / NAMES[0], RIGHT_ARM).position[0]
    config = physics_config(windings=1, H_ref=0.30)
    run, ctrl = run_model(physics_paper_model, config, 20.0, 'physics', start_right=start,
                          physics=physics)
    level = physics_paper_model.levels['single']
    assert abs(run.gli[-1] - level) < 0.15, run.gli[-1]
    assert run.gli[0] < level - 0.7
    assert not {e for _, e in run.events} - {'slip'}
    commands = run.commands[np.all(np.isfinite(run.commands), axis=1)]
    assert len(commands) > 1000 and np.all(KIN.arm_limits('right').contains(commands))
    assert np.abs(run.right[:, 6] - start[6]).max() > 0.5
    wound = np.flatnonzero(np.abs(run.gli - level) < 0.15)
    assert run.t_s[wound[0]] < config.seconds(ctrl.rate_hz) * 2 / 3, run.t_s[wound[0]]
    assert np.all(run.gli[wound[0]:] > level - 0.5)
    # after the plunge the hand goes to H_ref: the hand-distance shift, waiting for the
    # winding (without it this run ends at a demonstration's 0.266 m; docs/findings.md)
    assert abs(np.median(run.hand_m[-300:]) - 0.30) < 0.01, np.median(run.hand_m[-300:])


def test_a_target_between_the_levels_ends_at_a_level_with_the_hand_at_h_ref(
        physics_paper_model):
    """w_ref 2.2, between the physics levels 1.84 and 2.81 (the design card's), H_ref 0.45 m:
    no settled band has that GLI, and with the paper's GLI cost the cheapest end was a state
    partway through the plunge, at the plunge's hand distance: the run ended at GLI 2.09 with
    the hand at 0.23 m. With the cost's tolerance (the distance to the nearest level) the band
    ends wound once, nothing but slip, and the hand within 2 cm of H_ref."""
    from klwind_ros.core.simulation import run_model
    physics = physics_paper_model.profile.physics      # the set's own band: 48 nodes, 1 ms
    start = bagio.read_joint_states(BAGS / NAMES[0], RIGHT_ARM).position[0]
    config = physics_config(w_ref=2.2, H_ref=0.45)
    run, _ = run_model(physics_paper_model, config, 20.0, 'physics', start_right=start,
                       physics=physics)
    assert abs(run.gli[-1] - physics_paper_model.levels['single']) < 0.15, run.gli[-1]
    assert not {e for _, e in run.events} - {'slip'}
    assert abs(np.median(run.hand_m[-100:]) - 0.45) < 0.02, np.median(run.hand_m[-100:])


def test_the_planner_winds_the_physics_band_twice_in_closed_loop(physics_paper_model):
    """Two windings in the reduced physics closed loop: the planner (config/planner_physics.
    yaml as it is: its 17-s horizon) on the physics demonstrations' model against the physics
    band, H_ref 0.30 m from the first demonstration's start, for the 25 s the main job gave
    this set's two-winding cases (the profile's 40 s are the later set's). Judged
    on the physics band: it wound once first (a plateau of a second or more), ends within 0.15
    of the two-winding level with no compatibility event, every command within the URDF
    limits, and the hand within 1 cm of H_ref at the end."""
    from klwind_ros.core.simulation import run_model
    from klwind_ros.teach.plunge import load_plunge
    physics, _ = load_plunge(config_path('plunge.yaml'), config_path('scene.yaml'))
    start = bagio.read_joint_states(BAGS / NAMES[0], RIGHT_ARM).position[0]
    config = physics_config(windings=2, H_ref=0.30)
    run, _ = run_model(physics_paper_model, config, 25.0, 'physics',
                       start_right=start, physics=physics)
    levels = physics_paper_model.levels
    assert abs(run.gli[-1] - levels['double']) < 0.15, run.gli[-1]
    once = np.abs(run.gli - levels['single']) < 0.15
    assert once.sum() * np.median(np.diff(run.t_s)) > 1.0
    assert np.flatnonzero(once)[0] < np.flatnonzero(np.abs(run.gli - levels['double']) < 0.15)[0]
    assert not {e for _, e in run.events} - {'slip'}
    commands = run.commands[np.all(np.isfinite(run.commands), axis=1)]
    assert len(commands) > 2000 and np.all(KIN.arm_limits('right').contains(commands))
    assert abs(np.median(run.hand_m[-200:]) - 0.30) < 0.01, np.median(run.hand_m[-200:])


def test_the_planner_fed_by_the_band_estimator_winds_the_physics_band_once(
        physics_paper_model):
    """The planner's GLI feedback from the band estimator on the joints it was given (as on a
    real Baxter), not from the physics band, which decides the outcome: one winding at H_ref
    0.35 m, no event but slip. The GLI the controller was given is the estimator's placed
    band's wherever it was given, and none during the plunge's pointing (the world's band
    passed through would be given at every tick, and differ there by up to 0.7)."""
    from klwind_ros.core.band.estimator import BandEstimator
    from klwind_ros.core.simulation import run_model
    from klwind_ros.teach.plunge import load_plunge
    physics, _ = load_plunge(config_path('plunge.yaml'), config_path('scene.yaml'))
    start = bagio.read_joint_states(BAGS / NAMES[0], RIGHT_ARM).position[0]
    run, ctrl = run_model(physics_paper_model, physics_config(windings=1, H_ref=0.35), 20.0,
                          'physics', start_right=start, physics=physics, feedback='estimator')
    assert abs(run.gli[-1] - physics_paper_model.levels['single']) < 0.15, run.gli[-1]
    assert not {e for _, e in run.events} - {'slip'}
    estimator = BandEstimator(ctrl.geom, physics)
    estimates = [estimator.update(*KIN.frame_poses(('right_gripper', 'left_gripper'), right=q,
                                                   left=LEFT)) for q in run.measured]
    given = np.isfinite(run.measured_gli)
    assert np.array_equal(given, [not e.pointing for e in estimates])
    assert 0.1 < np.mean(~given) < 0.6
    assert np.allclose(run.measured_gli[given],
                       [e.gli for e, g in zip(estimates, given) if g], atol=1e-9)
    assert estimator.wraps == 1


def test_the_restart_starts_the_policy_again_at_the_measured_winding_count(physics_model):
    """gli_restart_s: once the measured GLI has stood for another winding count than the
    belief's for that long, the controller starts its policy again (time index 0) with the
    belief on the states at the measured count; not before, not with gli_feedback off, and
    not when no state is at that count (this model winds once only)."""
    from klwind_ros.core.control.controller import Controller, windings_at
    levels = physics_model.levels
    demo = bagio.read_joint_states(BAGS / NAMES[0], RIGHT_ARM)
    rate = float(physics_model.header['rate_hz'])
    ys = np.hstack([demo.position, demo.velocity])[::int(round(1000 / rate))][:200]

    counts = np.array([windings_at(g, levels) for g in physics_model.state_gli])

    def drive(gli, **changes):
        ctrl = Controller(physics_model, physics_config(
            **{'windings': 1, 'H_ref': 0.30, 'gli_restart_s': 0.5, **changes}))
        times, wound = [], []
        for y in ys[:80]:             # the start: hooked; the measured GLI says otherwise
            ctrl.tick(y[:7], y[7:], gli)
            times.append(ctrl.executor.t)
            wound.append(ctrl.executor.belief[counts == 1].sum())
        return ctrl, times, wound

    ctrl, times, wound = drive(levels['single'])
    assert ctrl.restarts_ == 1
    # the restart's tick: 0.5 s (50 ticks) of disagreement after the first update (the
    # belief is made there), and the time index back to one step
    k = next(i for i in range(1, len(times)) if times[i] < times[i - 1])
    assert (k, times[k - 1], times[k]) == (50, 50, 1)
    assert wound[k - 1] < 0.01 and wound[k] > 0.99        # the belief moved to the count
    for gli, changes in ((levels['single'], {'gli_feedback': False}),
                         (levels['single'], {'gli_restart_s': 0.0}),
                         (levels['single'] + 1.0, {}),          # two windings: no such state
                         (levels['hooked'], {})):               # the belief agrees
        ctrl, times, _ = drive(gli, **changes)
        assert ctrl.restarts_ == 0 and times == list(range(1, 81)), (gli, changes)


def test_a_band_pulled_unwound_restarts_the_plunge(physics_paper_model):
    """Deliver 4's case (issue 16): once the band is wound, its outer turn is tugged off over
    the object's head at 12 s (core.band.physics.BandTug, 15 N over 0.5 s): the physics band
    drops to the hooked level. With the GLI feedback alone the planner stays where it is
    (the belief keeps the wound states: the wrist roll's command stands) and the band ends
    unwound; with gli_restart_s the policy starts again at the measured count and commands
    the plunge again (its roll takes w2 below -1.5 rad within 4 s), every command within the
    limits. Whether that plunge winds again is not asserted: after tugs at 9 to 14 s it winds
    at one time of six, with either command rule (the expected pose at 12 s, the
    precision-weighted one at 9 s), the two rules' plunges nearly the same motion: a property
    of the band the tug leaves, not of the planner (docs/findings.md, "A band
    pulled unwound")."""
    from klwind_ros.core.band.physics import BandTug
    from klwind_ros.core.simulation import run_model
    from klwind_ros.teach.plunge import load_plunge
    physics, _ = load_plunge(config_path('plunge.yaml'), config_path('scene.yaml'))
    start = bagio.read_joint_states(BAGS / NAMES[0], RIGHT_ARM).position[0]
    level = physics_paper_model.levels['single']
    ends = {}
    for restart_s in (0.0, 1.0):
        config = physics_config(windings=1, H_ref=0.35, gli_restart_s=restart_s)
        run, ctrl = run_model(physics_paper_model, config, 30.0, 'physics',
                              start_right=start, physics=physics, tug=BandTug(at_s=12.0))
        before, after = run.gli[int(11.9 * 100)], run.gli[int(13.5 * 100)]
        assert abs(before - level) < 0.15 and after < level - 0.7, (before, after)
        commands = run.commands[np.all(np.isfinite(run.commands), axis=1)]
        assert np.all(KIN.arm_limits('right').contains(commands))
        ends[restart_s] = (run.gli[-1], ctrl.restarts_,
                           float(np.nanmin(run.commands[12 * 100:17 * 100, 6])))
    assert ends[0.0][0] < level - 0.7 and ends[0.0][1] == 0 and ends[0.0][2] > 1.5, ends
    assert ends[1.0][1] >= 1 and ends[1.0][2] < -1.5, ends
