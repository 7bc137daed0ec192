"""The manoeuvre at the hand distance asked (issue 29, deliver 2): the plunges' settings on lines
in H (config/plunge.yaml ``by_hand:``, ``by_hand_second:``), run from a home at H, retimed to
the acceleration limit (``motion:``). The table over 0.20 to 0.45 m at four
resolutions and under noise is ``bench/studies/physics_hand_function.py``
(docs/physics_world.md, "Winding at another hand distance")."""
import numpy as np
import pytest

pytest.importorskip('mujoco', reason='the physics world needs mujoco (tools/requirements.txt)')

from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.files import config_path, load_poses  # noqa: E402
from klwind_ros.teach.convergence import Resolution, measured_levels, strict_count  # noqa: E402
from klwind_ros.teach.plunge import (  # noqa: E402
    Plunge,
    PlungeByHand,
    load_plunge_by_hand,
    load_winding,
    load_winding_by_hand,
)
from klwind_ros.teach.plunge_teacher import home_pose  # noqa: E402
from klwind_ros.teach.search import run_sequence  # noqa: E402

BY_HAND = load_plunge_by_hand(config_path('plunge.yaml'))
WINDING = load_winding_by_hand(config_path('plunge.yaml'))
KIN = BaxterKinematics()
POSES = load_poses()
LEFT = np.array(POSES['left_hold'])
PHYSICS, _ = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
HOME = home_pose(KIN, LEFT, np.array(POSES['start_right']))


def levels_at(res: str) -> list[float]:
    """The hooked, once and twice wound levels measured at resolution ``res``."""
    return measured_levels(load_scene(config_path('scene.yaml')),
                           Resolution.parse(res).apply(PHYSICS), LEFT, HOME, KIN)


@pytest.mark.parametrize('res', ['80@0.5', '96@0.5'])
def test_the_plunge_on_its_lines_winds_once_at_both_ends_of_its_span(res):
    """From a home at 0.20 m and at 0.40 m (the finds' span), at two resolutions, the path
    retimed to the acceleration limit: the GLI rises by one winding's (the rise of a band
    started wound once, measured at the same resolution), no event but slip, the hand distance
    within 2 cm of H over the whole run (the nominal 0.30-m plunge dips to 0.20 m), no joint
    faster than 10 rad/s^2 over 50 ms (unretimed: 10.3 at 0.20 m)."""
    levels = levels_at(res)
    for hand_m in BY_HAND.span_m:
        row = run_sequence(WINDING.case(hand_m, 1, res))
        start, end = row['steps'][0][1], row['steps'][-1][1]
        assert strict_count(start, end, levels) == 1, (res, hand_m, start, end)
        assert set(row['events']) <= {'slip'}, (res, hand_m, row['events'])
        lo, hi = row['hand_m']
        assert hand_m - 0.02 <= lo and hi <= hand_m + 0.02, (res, hand_m, lo, hi)
        # away from the joint limits, not at the IK's clamp (0.05 rad inside them)
        assert row['limit_margin_rad'] > 0.05, (res, hand_m, row['limit_margin_rad'])
        assert row['peak_accel_rad_s2'] <= WINDING.accel_limit_rad_s2, (res, hand_m, row)


def test_peak_acceleration_of_a_smooth_move_and_of_a_corner():
    """A minimum-jerk move of 1 rad in 1 s peaks at 10 / sqrt(3) rad/s^2; a step from rest
    to 1 rad/s counts as 1 rad/s over the 50-ms window, 20 rad/s^2; a joint at rest, 0."""
    from klwind_ros.teach.moves import min_jerk, peak_acceleration
    t = np.linspace(0.0, 1.0, 101)
    path = np.column_stack([min_jerk(t), np.maximum(t - 0.5, 0.0), np.zeros_like(t)])
    peak = peak_acceleration(t, path)
    assert peak[0] == pytest.approx(10 / np.sqrt(3), rel=0.01)
    assert peak[1] == pytest.approx(20.0) and peak[2] == 0.0


def test_the_lines_pass_through_their_finds_and_refuse_to_extrapolate():
    """Two finds give the line through them; H outside the finds' span is refused unless a
    study asks; a table that is not one fails in one line."""
    base = {n: 0.0 for n in PlungeByHand.FITTED}
    lines = PlungeByHand(((0.2, dict(base, roll_deg=190.0, hand_m=0.25)),
                          (0.4, dict(base, roll_deg=170.0, hand_m=0.45))))
    at = lines.at(0.3, Plunge())
    assert at.roll_deg == pytest.approx(180.0) and at.hand_m == pytest.approx(0.35)
    assert at.roll_s == Plunge().roll_s                       # not fitted: the plunge's own
    with pytest.raises(ValueError, match='outside the finds'):
        lines.at(0.45)
    assert lines.at(0.45, extrapolate=True).roll_deg == pytest.approx(165.0)
    with pytest.raises(ValueError, match='two hand distances'):
        PlungeByHand(((0.2, base),))
    columns = {'home_m': [0.2, 0.4], **{n: [1.0, 2.0] for n in PlungeByHand.FITTED}}
    assert PlungeByHand.from_columns(columns).span_m == (0.2, 0.4)
    with pytest.raises(ValueError, match='same length'):
        PlungeByHand.from_columns(dict(columns, roll_deg=[1.0]))
    with pytest.raises(ValueError, match='columns'):
        PlungeByHand.from_columns({'home_m': [0.2, 0.4]})
    with pytest.raises(ValueError, match='finite'):
        PlungeByHand.from_columns(dict(columns, lean_deg=[0.0, float('nan')]))


def test_the_manoeuvre_by_hand_winds_twice_from_both_ends_at_two_finer_resolutions():
    """config/plunge.yaml's manoeuvre at H (``by_hand:``, the ``converged:`` valve,
    ``by_hand_second:``), from homes at 0.20 and 0.40 m, retimed to the acceleration limit, the
    wrist roll held below its cap: the strict count against the levels measured at each of 80
    and 96 nodes is 2, no event but slip, inside the URDF limits, within 10 rad/s^2. (The
    second plunge's hand distance dips to about 0.24 m from every home: a measured miss of the
    2-cm target, docs/physics_world.md; not asserted here.) The shipped 48-node second plunge
    leaves a drape at 80 nodes."""
    for res in ('80@0.5', '96@0.5'):
        levels = levels_at(res)
        for hand_m in WINDING.span_m(2):
            row = run_sequence(WINDING.case(hand_m, 2, res))
            start, end = row['steps'][0][1], row['steps'][-1][1]
            assert strict_count(start, end, levels) == 2, (res, hand_m, start, end)
            assert set(row['events']) <= {'slip'}, (res, hand_m, row['events'])
            assert row['w2max'] <= WINDING.w2_cap_rad and row['limit_margin_rad'] > 0.05, row
            assert row['peak_accel_rad_s2'] <= WINDING.accel_limit_rad_s2, row


def test_the_manoeuvre_by_hand_steps_and_its_bad_tables(tmp_path):
    """One winding is the first plunge on its lines; two add the valve and the second plunge
    on theirs; H outside the lines' span is refused; a file without ``motion:`` or with a bad
    acceleration limit fails in one line naming it."""
    one, two = WINDING.steps(0.3, 1), WINDING.steps(0.3, 2)
    assert [k for k, _ in one] == ['plunge'] and [k for k, _ in two] == ['plunge', 'valve',
                                                                         'plunge']
    assert one[0][1]['hand_m'] == pytest.approx(BY_HAND.at(0.3).hand_m)
    assert two[2][1] == WINDING.second.settings_at(0.3)
    case = WINDING.case(0.25, 2, '80@0.5')
    assert case['home_m'] == 0.25 and case['accel_limit'] == WINDING.accel_limit_rad_s2
    with pytest.raises(ValueError, match='outside'):
        WINDING.steps(0.45, 2)
    with pytest.raises(ValueError, match='turns 1 or 2'):
        WINDING.span_m(3)
    text = config_path('plunge.yaml').read_text()
    cut = tmp_path / 'no_motion.yaml'
    cut.write_text(text[:text.index('motion:')])
    with pytest.raises(ValueError, match='no_motion.yaml'):
        load_winding_by_hand(cut)
    bad = tmp_path / 'bad_limit.yaml'
    bad.write_text(text.replace('accel_limit_rad_s2: 10.0', 'accel_limit_rad_s2: -1'))
    with pytest.raises(ValueError, match='bad_limit.yaml.*acceleration limit'):
        load_winding_by_hand(bad)


def test_the_searches_refit_to_their_four_best_and_keep_some_of_the_old_gaussian():
    """The cross-entropy update the searches share (teach.search.cem_refit): the four best
    rows by score (higher is better), 0.7 of their mean and spread and 0.3 of the old."""
    from klwind_ros.teach.search import cem_refit
    pop = np.array([[0.0], [1.0], [2.0], [3.0], [4.0], [5.0]])
    mean, std = cem_refit(pop, [5, 4, 3, 2, 1, 0], np.array([10.0]), np.array([1.0]))
    assert mean[0] == pytest.approx(0.7 * 1.5 + 0.3 * 10.0)
    assert std[0] == pytest.approx(0.7 * np.std([0, 1, 2, 3]) + 0.3 * 1.0)


def test_a_branched_sequence_runs_as_the_whole_one():
    """The searches run a shared start once and branch it (copy.deepcopy of a
    :class:`~klwind_ros.teach.search.Sequence`, MuJoCo's model and data with it): two branches
    of the first plunge, each then the valve, end as the sequence run whole does (the GLI
    after each step, the events, the hand distance per step)."""
    import copy
    from klwind_ros.teach.search import Sequence, run_steps
    case = {'res': '48@1', 'steps': [['plunge', {}], ['valve', {}]]}
    whole = run_sequence(case)
    start = Sequence(case)
    run_steps(start, case['steps'][:1])
    for _ in range(2):
        branch = run_steps(copy.deepcopy(start), case['steps'][1:])
        for key in ('steps', 'events', 'hand_m_per_step', 'tension_n_per_step', 'w2max'):
            assert branch[key] == whole[key], key
    assert whole['steps'][-1][0] == 'valve' and len(start.out) == 2     # the start untouched
