"""The paper's grid and the robustness rows in the core closed loop (no DDS, deterministic).

The model is the paper's (K = 2000 from the ten shipped demonstrations). Each run is the
planner's core (solve, executor, limiter) against the mock's core (servo, winding world),
so these tests say what the method does; test_planner.py and test_pipeline.py show the same
over DDS.
"""
import numpy as np
import pytest

from klwind_ros.core.band.scene import scene_from_dict
from klwind_ros.core.control.config import PlannerConfig
from klwind_ros.core.robot.arm import Disturbance
from klwind_ros.core.robot.joints import RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.core.simulation import run_model
from klwind_ros.data import bagio, model_file
from klwind_ros.files import load_poses
from klwind_ros.data.training_data import demo_tracks

from conftest import DEMOS

SCALE = PlannerConfig().velocity_scale
KIN = BaxterKinematics()
POSES = load_poses()


def run(model_path, windings, hand_ref, disturbance=Disturbance(), band_start='hooked',
        **settings):
    """A 13 s run from the demonstrations' recorded start (demo_00's first sample)."""
    m = model_file.load(model_path)
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0]
    result, controller = run_model(m, PlannerConfig(windings=windings, H_ref=hand_ref,
                                                    **settings),
                                   13.0, disturbance=disturbance, start_right=start, kin=KIN,
                                   band_start=band_start)
    return result, controller.w_ref_, m.levels


def assert_meets_targets(result, windings, w_ref, levels, hand_ref, pushed=False):
    assert result.windings(levels) == windings
    assert abs(result.gli[-1] - w_ref) <= 0.15
    assert result.hand_rmse_m(hand_ref) <= 0.03
    assert not result.events
    limits = KIN.arm_limits('right')
    assert limits.contains(result.commands).all()
    step = np.abs(np.diff(result.commands, axis=0))
    assert np.all(step <= limits.velocity * SCALE * 0.01 + 1e-12)
    # what the arm did, not only what it was told: inside the limits, within its speed
    assert limits.contains(result.right).all()
    fast = np.any(np.abs(np.diff(result.right, axis=0)) > limits.velocity * 0.01 + 1e-9,
                  axis=1)
    assert fast.sum() == (1 if pushed else 0)          # only the push itself is a jump


def test_start_pose_is_the_demonstrations_start():
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0]
    start_right, left_hold = POSES['start_right'], POSES['left_hold']
    assert np.abs(start - np.array(start_right)).max() < 0.02       # tremor, quantisation
    assert abs(KIN.hand_distance(start_right, left_hold) - 0.291) < 1e-3


@pytest.mark.parametrize('windings', [1, 2])
@pytest.mark.parametrize('hand_ref', [0.20, 0.35, 0.45])
def test_paper_grid(paper_model, windings, hand_ref):
    result, w_ref, levels = run(paper_model, windings, hand_ref)
    assert_meets_targets(result, windings, w_ref, levels, hand_ref)


@pytest.mark.parametrize('windings,hand_ref,disturbance', [
    (2, 0.30, Disturbance()),                                       # held-out H_ref
    (2, 0.35, Disturbance(noise_rad=0.005, noise_seed=3)),
    (2, 0.35, Disturbance(latency_s=0.03)),
    (2, 0.35, Disturbance(push_at_s=4.0, push_rad=(0.15, 0, 0, -0.10, 0, 0, 0))),
], ids=['held-out H_ref', 'noise 5 mrad', 'latency 30 ms', 'push'])
def test_robustness(paper_model, windings, hand_ref, disturbance):
    result, w_ref, levels = run(paper_model, windings, hand_ref, disturbance)
    assert_meets_targets(result, windings, w_ref, levels, hand_ref,
                         pushed=disturbance.push_at_s is not None)


def test_the_push_moves_the_arm(paper_model):
    """The push is real: the arm leaves its path by about the push, then comes back."""
    push = Disturbance(push_at_s=4.0, push_rad=(0.15, 0, 0, -0.10, 0, 0, 0))
    pushed, _, _ = run(paper_model, 2, 0.35, push)
    calm, _, _ = run(paper_model, 2, 0.35)
    tick = 400
    assert pushed.right[tick, 0] - calm.right[tick, 0] > 0.1
    assert np.abs(pushed.right[-1] - calm.right[-1]).max() < 0.1


def test_velocities_in_the_filter_pick_the_wrong_branch(paper_model):
    """Why the executor filters on positions only (core.executor): with velocities the belief
    leaves the branch the policy chose, and the hand distance misses H_ref = 0.35 m. Without
    the hand-distance shift (the paper's command rule), which would move the wrong branch
    toward H_ref and hide which branch the belief took."""
    with_v, _, _ = run(paper_model, 2, 0.35, observe_velocities=True, hand_shift_max_m=0.0)
    without, _, _ = run(paper_model, 2, 0.35, hand_shift_max_m=0.0)
    assert with_v.hand_rmse_m(0.35) > 2 * without.hand_rmse_m(0.35)


def test_the_gli_feedback_counts_a_winding_already_on_the_band(paper_model):
    """The band starts wound once at the demonstrations' start pose: the joints say
    'hooked', the measured GLI says 'one winding'. With GLI feedback the planner adds one
    turn and ends at two windings; with the joints alone it makes two turns (three windings).
    An open-loop replay, or a planner that ignores the GLI, fails this."""
    fed, w_ref, levels = run(paper_model, 2, 0.35, band_start='wound1')
    blind, _, _ = run(paper_model, 2, 0.35, band_start='wound1', gli_feedback=False)
    assert abs(fed.gli[-1] - w_ref) <= 0.15
    assert fed.gli[-1] - fed.gli[0] == pytest.approx(levels['double'] - levels['single'],
                                                     abs=0.15)          # one turn added
    assert blind.gli[-1] - w_ref > 0.5                              # the finding, kept


def test_the_push_changes_the_commands(paper_model):
    """After a push the planner commands differently from the run without one: it sees the
    arm where the push put it (an open-loop replay commands the same either way)."""
    push = Disturbance(push_at_s=4.0, push_rad=(0.15, 0, 0, -0.10, 0, 0, 0))
    pushed, _, _ = run(paper_model, 2, 0.35, push)
    calm, _, _ = run(paper_model, 2, 0.35)
    after = slice(401, 500)
    # small (up to about 0.02 rad: the servo pulls the arm back by itself, docs/findings.md)
    # but not nothing: an open-loop replay's commands are the same to the bit
    assert np.abs(pushed.commands[after] - calm.commands[after]).max() > 1e-3


def winding_distances(model) -> np.ndarray:
    """The shipped demonstrations' winding hand distances, sorted (read from the bags)."""
    tracks = demo_tracks(DEMOS, float(model.header['rate_hz']),
                         scene_from_dict(model.header['scene']), KIN)
    return np.sort([t.winding_hand_m for t in tracks])


def largest_gap_midpoint(model):
    """The hand distance halfway across the widest gap between the shipped demonstrations'
    winding hand distances (read from the bags, not chosen for the test)."""
    ends = winding_distances(model)
    i = int(np.argmax(np.diff(ends)))
    return 0.5 * (ends[i] + ends[i + 1]), ends[i + 1] - ends[i]


@pytest.mark.parametrize('windings', [1, 2])
def test_a_sweep_between_every_pair_of_demonstrations(paper_model, windings):
    """The H_ref sweep reduced to a test (issue 11; bench/href_sweep.py is the whole one):
    halfway between every two demonstrations neighbouring in winding hand distance, the run
    winds the intended count, the hand ends within 1 cm of H_ref, and from when it first
    comes within 1 cm of H_ref (the start pose is at 0.29 m) its RMSE is at most 1.5 cm. A
    planner that ends where a demonstration did misses most of them (the gaps are 1 to 5 cm);
    one that shifts the hand by where the branch ends alone waits off H_ref while the branch
    is on the other side (1.9 cm after the approach at 0.305 m, one winding; 1.0 with the
    rule that never shifts away from H_ref)."""
    model = model_file.load(paper_model)
    ends = winding_distances(model)
    tail = int(3 * float(model.header['rate_hz']))
    misses = []
    for lo, hi in zip(ends[:-1], ends[1:]):
        if hi - lo < 0.01:
            continue                          # two demonstrations at one distance
        hand_ref = float(0.5 * (lo + hi))
        result, w_ref, levels = run(paper_model, windings, hand_ref)
        hand = np.asarray(result.hand_m)
        final = float(np.median(hand[-tail:]))
        near = np.flatnonzero(np.abs(hand - hand_ref) <= 0.01)
        after = float(np.sqrt(np.mean((hand[near[0]:] - hand_ref) ** 2))) if len(near) \
            else float('inf')
        if result.windings(levels) != windings or abs(final - hand_ref) > 0.01 or \
                after > 0.015:
            misses.append((round(hand_ref, 3), result.windings(levels), round(final, 3),
                           round(after, 4)))
    assert not misses, misses


@pytest.mark.parametrize('windings', [1, 2])
def test_the_hand_ends_between_the_demonstrations(paper_model, windings):
    """At the middle of the widest gap between the demonstrations' winding hand distances the
    planner ends within 1 cm of H_ref, with the intended windings; with the paper's command
    rule (no shift) it ends at a demonstration's hand distance, more than a third of the gap
    off. Every command stays inside the limits and the speed bound."""
    model = model_file.load(paper_model)
    hand_ref, gap = largest_gap_midpoint(model)
    assert gap > 0.03                   # a gap wide enough for the staircase to show
    shifted, w_ref, levels = run(paper_model, windings, float(hand_ref))
    paper, _, _ = run(paper_model, windings, float(hand_ref), hand_shift_max_m=0.0)
    tail = int(3 * float(model.header['rate_hz']))
    final_shifted = np.median(shifted.hand_m[-tail:])
    final_paper = np.median(paper.hand_m[-tail:])
    assert shifted.windings(levels) == windings and abs(shifted.gli[-1] - w_ref) <= 0.15
    assert abs(final_shifted - hand_ref) <= 0.01
    assert abs(final_paper - hand_ref) > gap / 3
    assert not shifted.events
    limits = KIN.arm_limits('right')
    assert limits.contains(shifted.commands).all() and np.all(np.isfinite(shifted.commands))
    step = np.abs(np.diff(shifted.commands, axis=0))
    assert np.all(step <= limits.velocity * SCALE * 0.01 + 1e-12)


def test_a_wide_shift_at_the_end_of_the_range_keeps_commands_safe(paper_model):
    """The largest shift allowed, at the edge of the reachable range: every command finite,
    inside the URDF limits and within the velocity bound, from the measured pose."""
    model = model_file.load(paper_model)
    start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0]
    hi = float(np.max(model.state_hand_distance_m))
    result, _, _ = run(paper_model, 2, hi, hand_shift_max_m=0.2)
    limits = KIN.arm_limits('right')
    commands = result.commands
    assert np.all(np.isfinite(commands)) and limits.contains(commands).all()
    bound = limits.velocity * SCALE * 0.01 + 1e-12
    assert np.all(np.abs(commands[0] - start) <= bound)
    assert np.all(np.abs(np.diff(commands, axis=0)) <= bound)


def test_the_starts_own_events_are_reported(paper_model):
    """An event the world reports at its first update (a start in collision: object jammed
    into the tool) is in the run's events at tick 0, as mock_baxter logs it; it once was
    dropped, since the first update made only the start state."""
    from klwind_ros.core.band.world import make_world
    from klwind_ros.core.control.controller import Controller
    from klwind_ros.core.robot.arm import SimulatedArm
    from klwind_ros.core.simulation import simulate

    class JammedStart:
        def __init__(self, world):
            self.world, self.geom, self.link_frames, self.first = world, world.geom, (), True

        def update(self, right_pose, left_pose, t_s, links=None):
            state = self.world.update(right_pose, left_pose, t_s, links)
            if self.first:
                state.events, self.first = list(state.events) + ['collision'], False
            return state

    model = model_file.load(paper_model)
    controller = Controller(model, PlannerConfig(windings=1, H_ref=0.30))
    poses = load_poses()
    run = simulate(controller, SimulatedArm(controller.limits, poses['start_right']),
                   JammedStart(make_world('kinematic', controller.geom)),
                   poses['left_hold'], 0.1)
    assert (0, 'collision') in run.events
