"""The first plunge at the hand distance asked (issue 29, deliver 2): its settings on lines in H
(config/plunge.yaml ``by_hand:``), run from a home at H. The table over 0.20 to 0.45 m at four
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
    load_converged_second,
    load_plunge_by_hand,
    load_winding,
)
from klwind_ros.teach.plunge_teacher import home_pose  # noqa: E402
from klwind_ros.teach.search import run_sequence  # noqa: E402

BY_HAND = load_plunge_by_hand(config_path('plunge.yaml'))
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
    """From a home at 0.20 m and at 0.40 m (the finds' span), at two resolutions: the GLI rises
    by one winding's (the rise of a band started wound once, measured at the same resolution),
    no event but slip, and the hand distance stays within 2 cm of H over the whole run (the
    nominal 0.30-m plunge does not: it dips to 0.20 m)."""
    levels = levels_at(res)
    for hand_m in BY_HAND.span_m:
        plunge = BY_HAND.at(hand_m)
        row = run_sequence({'res': res, 'home_m': hand_m, 'steps': [
            ['plunge', {n: getattr(plunge, n) for n in BY_HAND.FITTED}]]})
        start, end = row['steps'][0][1], row['steps'][-1][1]
        assert strict_count(start, end, levels) == 1, (res, hand_m, start, end)
        assert set(row['events']) <= {'slip'}, (res, hand_m, row['events'])
        lo, hi = row['hand_m']
        assert hand_m - 0.02 <= lo and hi <= hand_m + 0.02, (res, hand_m, lo, hi)
        # away from the joint limits, not at the IK's clamp (0.05 rad inside them)
        assert row['limit_margin_rad'] > 0.05, (res, hand_m, row['limit_margin_rad'])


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


def test_the_converged_second_plunge_winds_twice_at_two_finer_resolutions():
    """config/plunge.yaml ``converged:``: the first plunge, the valve and the second plunge,
    the wrist roll held below its cap, wind twice at 80 and at 96 nodes (the strict count
    against the levels measured at each), no event but slip, inside the URDF limits; the
    shipped 48-node second plunge leaves a drape at 80 nodes (docs/physics_world.md)."""
    valve, second, cap = load_converged_second(config_path('plunge.yaml'))
    for res in ('80@0.5', '96@0.5'):
        levels = levels_at(res)
        row = run_sequence({'res': res, 'w2cap': cap, 'steps': [
            ['plunge', {}], ['valve', {'spin_deg': valve.spin_deg}], ['plunge', second]]})
        start, end = row['steps'][0][1], row['steps'][-1][1]
        assert strict_count(start, end, levels) == 2, (res, start, end)
        assert set(row['events']) <= {'slip'}, (res, row['events'])
        assert row['w2max'] <= cap and row['limit_margin_rad'] > 0.05, row


def test_the_searches_refit_to_their_four_best_and_keep_some_of_the_old_gaussian():
    """The cross-entropy update the searches share (teach.search.cem_refit): the four best
    rows by score (higher is better), 0.7 of their mean and spread and 0.3 of the old."""
    from klwind_ros.teach.search import cem_refit
    pop = np.array([[0.0], [1.0], [2.0], [3.0], [4.0], [5.0]])
    mean, std = cem_refit(pop, [5, 4, 3, 2, 1, 0], np.array([10.0]), np.array([1.0]))
    assert mean[0] == pytest.approx(0.7 * 1.5 + 0.3 * 10.0)
    assert std[0] == pytest.approx(0.7 * np.std([0, 1, 2, 3]) + 0.3 * 1.0)
