"""Mutants the suite must kill (issue 15): each deliberately wrong implementation of
test/mutants/sitecustomize.py is swapped in for a run of the tests meant to catch it, and
those tests must fail. Prints the table: mutant, tests that failed, killed."""
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from conftest import REPO

SIM = 'test/test_simulation.py::'
CTRL = 'test/test_controller.py::'
PAUSE = 'test/test_arm_after_pause.py::'
MUTANTS = {
    'open_loop_replay': [SIM + 'test_the_gli_feedback_counts_a_winding_already_on_the_band',
                         SIM + 'test_the_push_changes_the_commands'],
    'no_gli_feedback': [SIM + 'test_the_gli_feedback_counts_a_winding_already_on_the_band'],
    'limiter_nan': ['test/test_controller.py::test_the_limiter_never_passes_a_nan_on',
                    'test/test_klcontrol.py::test_limiter_keeps_random_commands_safe'],
    'hmm_dense': ['test/test_hmm.py::test_em_never_lowers_the_likelihood_and_keeps_zeros'],
    'recorder_drop': ['test/test_record_roundtrip.py::'
                      'test_replay_at_1khz_is_recorded_without_loss'],
    'kl_no_log_guard': ['test/test_klcontrol.py::test_large_problem_does_not_underflow',
                        'test/test_klcontrol.py::test_states_with_no_finite_cost_to_go'],
    'no_variance_floor': ['test/test_trainer.py::test_small_model_round_trip'],
    'limiter_no_restart': [PAUSE + 'test_commands_stay_by_the_measured_pose_through_pauses_'
                           'jumps_and_broken_states',
                           PAUSE + 'test_a_paused_and_hand_moved_arm_gets_its_first_command_'
                           'next_to_it'],
    'limiter_kept_across_retarget': [CTRL + 'test_a_retarget_and_a_pause_start_again_from_'
                                     'the_measured_pose'],
    'executor_value_early': ['test/test_klcontrol.py::test_the_executors_command_is_its_'
                             'formula'],
    'recorder_header_log_time': ['test/test_record_roundtrip.py::test_receive_mode_logs_the_'
                                 'receive_time_not_the_old_stamps'],
    'filter_without_joints': [CTRL + 'test_the_belief_follows_the_measured_joints'],
    'no_hand_cost': [CTRL + 'test_the_hand_distance_target_moves_the_hand'],
    'deactivate_keeps_commanding': ['test/test_planner_lifecycle.py::test_configured_not_'
                                    'active_publishes_nothing_then_arms_and_disarms'],
    'overlap_culled_wrong': ['test/test_physics_world.py::test_the_fast_world_gives_the_'
                             'reference_series'],
    'preflight_left_against_itself': ['test/test_preflight.py::test_arms_away_from_their_'
                                      'poses_a_wrong_interface_and_another_scene_fail'],
}


#: mutant runs side by side (each a pytest process that mostly waits: imports, DDS discovery)
RUNS_AT_ONCE = 2


def run_with(mutant: str, tests: list[str], domain: int) -> tuple[int, list[str], str]:
    """One pytest run of ``tests`` with ``mutant`` swapped in, in ROS domain ``domain`` (runs
    side by side must not hear each other's nodes)."""
    env = dict(os.environ, KLWIND_MUTANT=mutant, KLWIND_TEST_ROS_DOMAIN=str(domain),
               PYTHONPATH=os.pathsep.join([str(REPO / 'test' / 'mutants'), str(REPO),
                                           os.environ.get('PYTHONPATH', '')]))
    # a plain pytest run, not another xdist worker (its conftest then takes ``domain``)
    env = {k: v for k, v in env.items() if not k.startswith('PYTEST_XDIST')}
    out = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          '-o', 'addopts=', *tests], capture_output=True, text=True,
                         cwd=REPO, env=env, timeout=900)
    failed = re.findall(r'^FAILED (\S+)', out.stdout, re.M)
    return out.returncode, failed, out.stdout[-2000:]


def test_every_mutant_is_killed(paper_model, capsys):
    """paper_model: the default model is built (and cached) once, for the mutants' runs."""
    from sitecustomize_names import mutant_names
    assert set(MUTANTS) == set(mutant_names()), 'a mutant without tests, or tests without one'
    rows, alive = [], []
    with ThreadPoolExecutor(RUNS_AT_ONCE) as pool:
        runs = list(pool.map(lambda item: run_with(*item[1], domain=150 + item[0]),
                             enumerate(MUTANTS.items())))
    for mutant, (code, failed, tail) in zip(MUTANTS, runs):
        killed = code != 0 and bool(failed)
        rows.append(f'| {mutant} | {", ".join(f.split("::")[-1] for f in failed) or "none"} | '
                    f'{"yes" if killed else "NO"} |')
        if not killed:
            alive.append((mutant, tail))
    with capsys.disabled():
        print('\n\n| mutant | tests that failed | killed |\n|---|---|---|\n' + '\n'.join(rows))
    assert not alive, alive


@pytest.mark.parametrize('mutant', ['limiter_nan'])
def test_the_tests_pass_without_the_mutant(mutant):
    """The control: the same tests pass with no mutant swapped in."""
    code, failed, tail = run_with('', MUTANTS[mutant], domain=150)
    assert code == 0, tail
