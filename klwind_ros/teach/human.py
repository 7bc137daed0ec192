"""The second demonstrator: a teacher stand-in with a human's variability (issue 11).

The scripted teacher (:mod:`.teacher`) starts every demonstration at one pose, stirs at a
steady speed, holds its height through a turn and drifts 1 cm between turns. This one does
what a person teaching the robot by hand would:

* starts where it happens to be: the wrist a few cm from the home pose (up to 3 cm per
  axis, kept through the demonstration), the rod tilted 19 to 27 degrees (the home pose: 23)
  at an azimuth up to 14 degrees off;
* stirs at a speed that varies within a turn (two harmonics, up to 30% of the mean each)
  and between turns (2.8 to 4.2 s each);
* stops in the middle of a turn now and then (half of the turns, 0.15 to 0.4 s, at 30 to
  70% of the turn), and pauses 0.3 to 1.5 s between the turns;
* lets the hand distance change while winding: the wrist height drifts up to 2 cm over each
  turn and steps up to 1.5 cm between them;
* trembles: the scripted teacher's slow sway, larger (3 mm, 1.2 degrees), plus a
  physiological tremor of 0.5 mm at 8 to 12 Hz.

Its hand distance is drawn from the whole of HAND_RANGE_M, not stratified for a grid. The
joints, quantisation, velocities and checks are the scripted teacher's
(:func:`.stirring.execute`, :func:`.stirring.check`).
"""
from __future__ import annotations

import numpy as np

from ..core.band.scene import SceneGeometry
from ..core.robot.ik import ArmIK
from ..core.robot.kinematics import BaxterKinematics
from .moves import min_jerk
from .stirring import (
    HAND_RANGE_M,
    START_AZIMUTH_RAD,
    START_CONE_DEG,
    Demonstration,
    TeacherSetup,
    cone_direction,
    cruise,
    execute,
    tremor,
    wrist_height_for,
)


def _fast_tremor(rng: np.random.Generator, t: np.ndarray, amplitude: float) -> np.ndarray:
    """Physiological tremor: three sines at 8 to 12 Hz per axis, (N, 3)."""
    out = np.zeros((len(t), 3))
    for _ in range(3):
        out += np.sin(2 * np.pi * rng.uniform(8.0, 12.0, 3) * t[:, None]
                      + rng.uniform(0, 2 * np.pi, 3))
    return amplitude * out / 3


def _turn_progress(t: np.ndarray, start_s: float, turn_s: float, speed: tuple,
                   stop: tuple | None) -> np.ndarray:
    """Progress 0 -> 1 of one turn that starts at ``start_s`` and stirs for ``turn_s`` s:
    the steady cruise of the scripted teacher, time-warped by two harmonics (``speed`` =
    (b1, phase1, b2, phase2), |b1| + |b2| < 1 keeps it moving forward), and held for
    ``stop`` = (at, seconds) if given (``at``: the fraction of the turn's time)."""
    x = (t - start_s) / turn_s
    if stop is not None:
        at, hold_s = stop
        held = hold_s / turn_s
        x = np.where(x < at, x, np.where(x < at + held, at, x - held))
    x = np.clip(x, 0.0, 1.0)
    b1, f1, b2, f2 = speed
    # w(0) = 0 and w(1) = 1 (the sines are periodic), w' = 1 + b1 cos(2 pi x + f1)
    # + b2 cos(4 pi x + f2) > 0
    warp = (x + b1 / (2 * np.pi) * (np.sin(2 * np.pi * x + f1) - np.sin(f1))
            + b2 / (4 * np.pi) * (np.sin(4 * np.pi * x + f2) - np.sin(f2)))
    return cruise(np.clip(warp, 0.0, 1.0))


def generate(seed: int, geom: SceneGeometry, setup: TeacherSetup = TeacherSetup(),
             kin: BaxterKinematics | None = None,
             hand_range_m: tuple = HAND_RANGE_M) -> Demonstration:
    """One demonstration of the second demonstrator from ``seed`` (deterministic), winding
    about a hand distance drawn from ``hand_range_m`` (m)."""
    kin = kin or BaxterKinematics()
    rng = np.random.default_rng(seed)
    p = {
        'style': 'human',
        'start_offset_m': rng.uniform(-0.03, 0.03, 3).tolist(),
        'start_cone_deg': START_CONE_DEG + rng.uniform(-4.0, 4.0),
        'start_azimuth_rad': START_AZIMUTH_RAD + rng.uniform(-0.25, 0.25),
        'start_hold_s': rng.uniform(0.2, 0.8),
        'approach_s': rng.uniform(0.5, 1.2),
        'turn1_s': rng.uniform(2.8, 4.2),
        'pause_s': rng.uniform(0.3, 1.5),
        'turn2_s': rng.uniform(2.8, 4.2),
        'cone_deg': rng.uniform(19.0, 27.0),
        'hand_target_m': rng.uniform(*hand_range_m),
        'drift1_m': rng.uniform(-0.02, 0.02),
        'step_m': rng.uniform(-0.015, 0.015),
        'drift2_m': rng.uniform(-0.02, 0.02),
    }
    speeds = [(rng.uniform(-0.3, 0.3), rng.uniform(0, 2 * np.pi),
               rng.uniform(-0.3, 0.3), rng.uniform(0, 2 * np.pi)) for _ in range(2)]
    stops = [(rng.uniform(0.3, 0.7), rng.uniform(0.15, 0.4)) if rng.random() < 0.5 else None
             for _ in range(2)]
    p['speed'] = [list(v) for v in speeds]
    p['mid_turn_stops'] = [list(v) if v else None for v in stops]
    p['wrist_dz1_m'] = wrist_height_for(p['hand_target_m'], p['cone_deg'], kin, setup)
    stirs = [p['turn1_s'] + (stops[0][1] if stops[0] else 0.0),
             p['turn2_s'] + (stops[1][1] if stops[1] else 0.0)]
    t1 = p['start_hold_s'] + p['approach_s']
    t2 = t1 + stirs[0]
    t3 = t2 + p['pause_s']
    t4 = t3 + stirs[1]
    p['end_hold_s'] = max(0.4, 11.0 + rng.uniform(-0.5, 0.5) - t4)
    duration = t4 + p['end_hold_s']
    n = int(round(duration * setup.rate_hz))
    t = np.arange(n) / setup.rate_hz
    turn1 = _turn_progress(t, t1, p['turn1_s'], speeds[0], stops[0])
    turn2 = _turn_progress(t, t3, p['turn2_s'], speeds[1], stops[1])
    psi = p['start_azimuth_rad'] + 2 * np.pi * (turn1 + turn2)
    approach = min_jerk((t - p['start_hold_s']) / p['approach_s'])
    dz = (p['wrist_dz1_m'] * approach + p['drift1_m'] * turn1
          + p['step_m'] * min_jerk((t - t2) / (t3 - t2)) + p['drift2_m'] * turn2)
    cone = p['start_cone_deg'] + (p['cone_deg'] - p['start_cone_deg']) * approach
    alpha = np.radians(cone) + tremor(rng, t, np.radians(1.2), 1)[:, 0]
    ik = ArmIK(kin, 'right', setup.right_base, position_frame='right_w1')
    wrist0, _ = ik.forward(np.asarray(setup.right_base))
    wrist = (wrist0 + np.asarray(p['start_offset_m']) + dz[:, None] * np.array([0.0, 0.0, 1.0])
             + tremor(rng, t, 0.003, 3) + _fast_tremor(rng, t, 0.0005))
    demo = execute(seed, t, wrist, cone_direction(alpha, psi), geom, setup, kin, p)
    p['duration_s'] = duration
    return demo
