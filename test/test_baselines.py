"""The baseline comparison of the main job (job/baselines.py): every controller, in the world
asked for, and its table."""
import numpy as np

from klwind_ros.job.baselines import KINDS, BaselineRow, Condition, compare, table

from conftest import DEMOS


def test_compare_runs_every_controller_in_the_world_asked_for(small_model):
    """The same condition in the kinematic world and against the physics band (the plunge's
    world): the band starts hooked in both, at the kinematic world's hooked level (1.11) and
    at the physics band's (0.85), so a comparison that ignored the world would give the same
    GLI error in both."""
    from klwind_ros.core.band.physics import load_physics
    from klwind_ros.core.band.scene import scene_from_dict
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio, model_file
    from klwind_ros.files import config_path
    from klwind_ros.data.training_data import demo_tracks
    model = model_file.load(small_model)
    demos = demo_tracks(DEMOS[:3], float(model.header['rate_hz']),
                        scene_from_dict(model.header['scene']))
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0]
    condition = (Condition('grid', 1, 0.35),)
    kinematic = compare(model, demos, start, condition, seconds=1.0)
    physics = compare(model, demos, start, condition, seconds=1.0, world='physics',
                      physics=load_physics(config_path('scene.yaml'),
                                           config_path('plunge.yaml')))
    for rows in (kinematic, physics):
        assert len(rows) == 1 and set(rows[0].results) == set(KINDS)
        for reached, gli_error, rmse in rows[0].results.values():
            assert reached in (0, 1, 2) and np.isfinite(gli_error) and np.isfinite(rmse)
    for kind in KINDS:
        # w_ref is the model's one-winding level in both; the band's GLI is not
        assert abs(kinematic[0].results[kind][1] - physics[0].results[kind][1]) > 0.1


def test_the_table_has_an_events_column_only_where_a_run_had_events():
    quiet = BaselineRow('grid', 1, 0.35, {k: (1, 0.02, 0.011) for k in KINDS},
                        {k: [] for k in KINDS})
    lines = table([quiet]).splitlines()
    assert 'events' not in lines[0] and lines[2].count('|') == 3 + len(KINDS)
    assert '1 / 1, 0.020, 1.1' in lines[2]
    pushed = BaselineRow('pushed at 4 s', 1, 0.35, {k: (0, 0.9, 0.05) for k in KINDS},
                         {'kl': ['collision', 'slip'], 'replay': ['slip']})
    lines = table([quiet, pushed]).splitlines()
    assert lines[0].endswith('events (kl / replay / replay-closed-loop) |')
    assert lines[3].endswith('| collision, slip / slip / none |')
    assert lines[2].endswith('| none / none / none |')


def test_the_rows_are_the_same_from_worker_processes_as_from_one(small_model):
    """compare() shares its runs among processes: the rows must be those one process makes,
    in the conditions' order (a worker that lost its seed, or a pool that returned runs as
    they finished, would differ); the noisy condition checks that the noise is seeded per run."""
    from klwind_ros.core.band.scene import scene_from_dict
    from klwind_ros.core.robot.arm import Disturbance
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio, model_file
    from klwind_ros.data.training_data import demo_tracks
    model = model_file.load(small_model)
    demos = demo_tracks(DEMOS[:3], float(model.header['rate_hz']),
                        scene_from_dict(model.header['scene']))
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0]
    conditions = (Condition('grid', 2, 0.45),
                  Condition('noise', 1, 0.20, Disturbance(noise_rad=0.005)))
    serial = compare(model, demos, start, conditions, seconds=1.5, workers=1)
    shared = compare(model, demos, start, conditions, seconds=1.5, workers=2)
    assert [r.condition for r in shared] == ['grid', 'noise']
    assert shared == serial
    # and the two conditions differ, so a mix-up between them would show
    assert serial[0].results != serial[1].results


def test_a_replay_of_two_windings_replays_a_demonstration_that_winds_twice(small_model):
    """A set of one- and two-winding demonstrations (the physics world's): for two windings
    the replay takes the nearest that winds twice, not the nearest of all (a one-winding
    demonstration replayed cannot wind twice: at 0.35 m the nearest of all, wound once at
    0.363 m, was replayed); for one winding the nearest of all."""
    from klwind_ros.core.control.baselines import DemoTrack, ReplayController
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.data import model_file
    model = model_file.load(small_model)
    levels = model.levels
    lo, hi = np.min(model.state_hand_distance_m), np.max(model.state_hand_distance_m)
    h = 0.5 * (lo + hi)
    n = 200

    def track(end_gli, hand_m):
        gli = np.interp(np.arange(n), [0, 50, 100, n], [levels['hooked'], levels['hooked'],
                                                         end_gli, end_gli])
        return DemoTrack(np.zeros((n, 7)) + end_gli, np.full(n, hand_m), gli)
    demos = [track(levels['single'], h), track(levels['double'], h + 0.3 * (hi - h))]
    for windings, chosen in ((2, 1), (1, 0)):
        ctrl = ReplayController(model, demos, PlannerConfig(windings=windings, H_ref=h))
        assert ctrl.demo_index_ == chosen, (windings, ctrl.demo_index_)
