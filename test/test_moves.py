"""The scripted motions' timing (klwind_ros.teach.moves.retime): a path retimed to an
acceleration limit keeps its positions, its speed limit and its order, and no joint's velocity
changes faster than the limit over 50 ms, the arm at rest before and after (issue 29: the
physics manoeuvre within 10 rad/s^2)."""
import numpy as np
import pytest

from klwind_ros.teach.moves import min_jerk, peak_acceleration, retime

#: speed limits of a 7-joint arm like Baxter's (shoulder and elbow 2, wrist 4 rad/s)
LIMITS = np.array([2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0])


def at_rest(times, path):
    """peak_acceleration with the arm still for a second before and after the path."""
    rest = np.concatenate([[times[0] - 1.0], times, [times[-1] + 1.0]])
    return peak_acceleration(rest, np.vstack([path[:1], path, path[-1:]]))


def wiggly(seed: int, n: int = 600) -> np.ndarray:
    """A smooth random joint path of n steps, fast enough that the speed limit binds."""
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 1.0, n)
    freq = np.arange(1, 6) * 4.0
    return np.column_stack([np.sin(np.outer(x, freq) @ rng.normal(size=5)) for _ in LIMITS])


@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('limit', [10.0, 3.0])
def test_a_retimed_path_is_within_its_acceleration_and_speed_limits(seed, limit):
    path = wiggly(seed)
    plain = retime(path, LIMITS, 100.0, 0.45)
    assert at_rest(plain, path).max() > limit            # the case needs the retiming
    times = retime(path, LIMITS, 100.0, 0.45, accel_limit=limit)
    assert times[0] == 0.0 and np.all(np.diff(times) >= np.diff(plain) - 1e-12)
    assert at_rest(times, path).max() <= limit
    speed = np.abs(np.diff(path, axis=0)) / np.diff(times)[:, None]
    assert np.all(speed <= 0.45 * LIMITS + 1e-9)


def test_a_corner_is_rounded_and_a_path_already_within_is_left_alone():
    """A ramp that stops dead (the wrist roll at a cap) steps the velocity by 1.5 rad/s: 30
    rad/s^2 over 50 ms from rest and at the corner; retimed, the corner costs time, not
    acceleration. A slow minimum-jerk move is already within 10 rad/s^2: unchanged."""
    t = np.arange(300) / 100.0
    ramp = np.column_stack([np.minimum(1.5 * t, 2.0)] + [np.zeros_like(t)] * 6)
    times = retime(ramp, LIMITS, 100.0, 0.45, accel_limit=10.0)
    assert at_rest(retime(ramp, LIMITS, 100.0, 0.45), ramp).max() == pytest.approx(18.0)
    assert at_rest(times, ramp).max() <= 10.0 and times[-1] > 3.0
    slow = np.column_stack([0.5 * min_jerk(np.linspace(0.0, 1.0, 301))] * 7)
    np.testing.assert_array_equal(retime(slow, LIMITS, 100.0, 0.45, accel_limit=10.0),
                                  retime(slow, LIMITS, 100.0, 0.45))


def test_a_limit_that_cannot_be_met_is_refused():
    """A limit that needs more rounds than allowed: ValueError, not a path over its limit."""
    with pytest.raises(ValueError, match='accelerations above'):
        retime(wiggly(0), LIMITS, 100.0, 0.45, accel_limit=1e-3, rounds=5)
