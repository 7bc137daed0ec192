"""The hand-distance shift's pieces (issue 11): the hand axis and the shift's bound and lag.
The closed loop between the demonstrations is in test_simulation.py, the policy's expected
end in test_klcontrol.py."""
import numpy as np
import pytest

from klwind_ros.core.control.hand_shift import HandShift, hand_directions
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.files import load_poses

KIN = BaxterKinematics()
POSES = load_poses()


def test_the_hand_axis_moves_the_hand_distance_and_keeps_the_gripper_turned():
    """A step of eps along the direction changes the hand distance by eps (to first order)
    and the right gripper's rotation by much less than the joints turn."""
    rng = np.random.default_rng(4)
    limits = KIN.arm_limits('right')
    start = np.asarray(POSES['start_right'], dtype=float)
    poses = np.clip(start + rng.normal(0, 0.3, (12, 7)), limits.lower, limits.upper)
    left = np.asarray(POSES['left_hold'], dtype=float)
    directions = hand_directions(KIN, poses, left)
    eps = 1e-4
    for q, d in zip(poses, directions):
        moved = KIN.hand_distance(q + eps * d, left) - KIN.hand_distance(q, left)
        assert abs(moved - eps) < 0.02 * eps
        r0, = KIN.frame_poses(['right_gripper'], right=q)
        r1, = KIN.frame_poses(['right_gripper'], right=q + eps * d)
        turned = np.arccos(np.clip((np.trace(r0[:3, :3].T @ r1[:3, :3]) - 1) / 2, -1, 1))
        assert turned < 0.02 * eps * np.linalg.norm(d)


def test_the_shift_is_bounded_and_the_filter_sees_it_late():
    k, horizon = 4, 10
    end = np.tile(np.array([0.20, 0.25, 0.30, np.nan]), (horizon + 1, 1))
    shift = HandShift(np.ones((k, 7)), end[:, :3], 0.40, max_m=0.05, lag=2)
    belief = np.array([0.0, 0.0, 1.0])
    assert shift.filter_shift_m() == 0.0
    given = [shift.command_shift_m(belief, t) for t in range(3)]
    assert given == [0.05, 0.05, 0.05]                    # 0.10 wanted, clipped to 0.05
    shift2 = HandShift(np.ones((k, 7)), end[:, :3], 0.26, max_m=0.05, lag=2)
    seen = []
    for t, b in enumerate(([1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0, 0, 1.0])):
        seen.append(shift2.filter_shift_m())
        shift2.command_shift_m(np.array(b), t)
    # commands: 0.05 (0.06 clipped), 0.01, -0.04, -0.04; the filter two commands late
    np.testing.assert_allclose(seen, [0.0, 0.0, 0.05, 0.01])
    nan_end = HandShift(np.ones((k, 7)), end[:, 1:], 0.26, max_m=0.05, lag=0)
    assert nan_end.command_shift_m(np.array([0.0, 0.0, 1.0]), 0) == 0.0   # NaN: keep the last
    gated = HandShift(np.ones((k, 7)), end[:, :3], 0.40, max_m=0.05, lag=1,
                      gate=np.array([False, True, True]))
    assert gated.command_shift_m(np.array([1.0, 0.0, 0.0]), 0) == 0.0      # none at the gate
    assert gated.command_shift_m(np.array([0.5, 0.0, 0.5]), 1) == 0.025    # half of 0.05


def test_the_shift_never_moves_the_hand_away_from_the_target():
    """The command's shift corrects where the branch is expected to end, but the shifted hand
    distance now is never further from H_ref than the unshifted one: no shift while the
    belief is on the other side of H_ref from where it ends, the smaller correction while
    both are on one side, and the end's whole correction once they agree (a shift by the end
    alone waited 3.5 s off H_ref on the sweep, docs/findings.md)."""
    rng = np.random.default_rng(5)
    k, horizon, hand_ref, max_m = 6, 8, 0.30, 0.05
    for _ in range(200):
        end = rng.uniform(0.2, 0.4, (horizon + 1, k))
        shift = HandShift(np.ones((k, 7)), end, hand_ref, max_m=max_m, lag=1)
        belief = rng.dirichlet(np.ones(k))
        t = int(rng.integers(0, horizon))
        given = shift.command_shift_m(belief, t)
        now, ends_at = belief @ end[-1], belief @ end[t]
        assert abs(hand_ref - (now + given)) <= abs(hand_ref - now) + 1e-15
        assert abs(given) <= max_m
        if (hand_ref - now) * (hand_ref - ends_at) <= 0:
            assert given == 0.0
        else:
            assert np.sign(given) == np.sign(hand_ref - ends_at)
            assert abs(given) == min(abs(hand_ref - now), abs(hand_ref - ends_at), max_m)
    # where now and end agree (the last tick), the end's whole correction
    end = np.tile(np.array([0.27, 0.33]), (horizon + 1, 1))
    shift = HandShift(np.ones((2, 7)), end, hand_ref, max_m=max_m, lag=1)
    assert shift.command_shift_m(np.array([0.0, 1.0]), horizon) == pytest.approx(-0.03)
