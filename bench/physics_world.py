"""Checks of the physics world that a reader can rerun: holding, and the demonstrations.

  .venv/bin/python bench/physics_world.py [hold] [replay] [--figures docs/figures]

hold: for the band started hooked, wound once and wound twice, the holding path (the right
gripper above the left, object at right angles to the band; hand distance 0.30 -> 0.20 ->
0.45 -> 0.30 m, 2 s a leg, 1 s hold). Printed: the GLI at the start and the end and its
largest change, the events, the tension at 0.20, 0.30, 0.45 m; physics_tension.png plots
tension against hand distance. The same checks are test/test_physics_world.py.

replay: each shipped demonstration's recorded right- and left-arm joints (bags/demo_*, every
10th of the 1 kHz joint states: 100 Hz) through the Baxter forward kinematics into the
physics world, the band hooked at the first frame. Printed: per demonstration, the GLI of the
recorded (kinematic world) band and of the physics band at the start, after the first
winding and at the end, and the physics events; physics_replay.png shows both GLIs over time.
Figures and tables: docs/physics_world.md.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.band.world import advance, make_world  # noqa: E402
from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.teach.moves import hand_distance_path  # noqa: E402
from klwind_ros.data import bagio  # noqa: E402
from klwind_ros.data.band_series import read_band_series  # noqa: E402
from klwind_ros.files import load_poses  # noqa: E402
from klwind_ros.files import config_path
from klwind_ros.job.snapshot import save_strip, snapshot_image  # noqa: E402

SNAPSHOT_DEMO = 'demo_05'
SNAPSHOT_S = (0.0, 1.5, 2.5, 3.2, 3.4)


def hold(out: Path) -> int:
    kin = BaxterKinematics()
    poses = load_poses()
    left = np.array(poses['left_hold'])
    geom = load_scene(config_path('scene.yaml'))
    times, path = hand_distance_path(kin, (0.30, 0.20, 0.45, 0.30), left,
                                     np.array(poses['start_right']))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    print('| start | GLI start -> end (largest change) | 7-vertex polygon GLI at the end | '
          'events | tension at 0.20 / 0.30 / 0.45 m (N) |')
    print('|---|---|---|---|---|')
    for start in ('hooked', 'wound1', 'wound2'):
        world = make_world('physics', geom, start=start)
        world.report_contact_polygon = True
        states = [advance(world, kin, q, left, t) for t, q in zip(times, path)]
        gli = np.array([s.gli for s in states])
        hand = np.array([s.hand_distance_m for s in states])
        tension = np.array([s.tension_n for s in states])
        at = [np.median(tension[np.abs(hand - h) < 0.005]) for h in (0.20, 0.30, 0.45)]
        events = [e for s in states for e in s.events]
        poly = states[-1].contact_gli
        print(f'| {start} | {gli[0]:.3f} -> {gli[-1]:.3f} ({np.abs(gli - gli[0]).max():.3f}) | '
              f'{"-" if poly is None else f"{poly:.3f}"} | {", ".join(events) or "none"} | '
              f'{at[0]:.2f} / {at[1]:.2f} / {at[2]:.2f} |', flush=True)
        ax.plot(hand[100:], tension[100:], '.', ms=2, label=start)
    ax.set_xlabel('hand distance (m)')
    ax.set_ylabel('band tension, median over edges (N)')
    ax.set_title('Physics band: tension against hand distance')
    ax.grid(alpha=0.3)
    ax.legend(markerscale=6)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f'\nfigure: {out}')
    return 0



def replay(out: Path) -> int:
    geom = load_scene(config_path('scene.yaml'))
    kin = BaxterKinematics()
    manifest = json.loads((REPO / 'bags' / 'demos.json').read_text())
    rows, curves = [], []
    t0 = time.monotonic()
    for entry in manifest['demos']:
        bag = REPO / 'bags' / entry['name']
        joints = bagio.read_joint_states(bag, RIGHT_ARM + LEFT_ARM)
        q = joints.position[::10]
        t = (joints.stamp_ns[::10] - joints.stamp_ns[0]) * 1e-9
        kinematic = read_band_series(bag, geom, kin)
        world = make_world('physics', geom)
        states, frames = [], []
        for ti, qi in zip(t, q):
            states.append(advance(world, kin, qi[:7], qi[7:], ti))
            if entry['name'] == SNAPSHOT_DEMO and any(abs(ti - s) < 0.005
                                                      for s in SNAPSHOT_S):
                lookat = 0.5 * (states[0].rod.mean(axis=0) + states[0].band.mean(axis=0))
                frames.append((f'{entry["name"]}, {ti:.1f} s, GLI {states[-1].gli:.2f}',
                               snapshot_image(world, states[-1], lookat)))
        if frames:
            strip = save_strip(frames, out.with_name('physics_replay_snapshots.png'),
                               f'{SNAPSHOT_DEMO} replayed into the physics band')
            print(f'  snapshots: {strip}')
        gli = np.array([s.gli for s in states])
        p = entry['params']
        turn1 = p['start_hold_s'] + p['approach_s'] + p['turn1_s'] + 0.5 * p['pause_s']
        k_t = kinematic.t_s
        at = lambda series, times, when: float(series[np.searchsorted(times, when)])  # noqa
        events = sorted({e for s in states for e in s.events},
                        key=[e for s in states for e in s.events].index)
        rows.append((entry['name'], np.median([s.hand_distance_m for s in states[-300:]]),
                     kinematic.gli[0], at(kinematic.gli, k_t, turn1), kinematic.gli[-1],
                     gli[0], at(gli, t, turn1), gli[-1], events))
        curves.append((entry['name'], k_t, kinematic.gli, t, gli))
        print(f'  {entry["name"]}: physics GLI {gli[0]:.2f} -> {gli[-1]:.2f}', flush=True)
    print(f'\n{len(rows)} demonstrations replayed in {time.monotonic() - t0:.0f} s\n')
    print('| demo | hand distance (m) | kinematic GLI start / turn 1 / end | physics GLI start / '
          'turn 1 / end | physics events (in order) |')
    print('|---|---|---|---|---|')
    for name, hand, k0, k1, k2, p0, p1, p2, events in rows:
        print(f'| {name} | {hand:.2f} | {k0:.2f} / {k1:.2f} / {k2:.2f} | {p0:.2f} / {p1:.2f} / '
              f'{p2:.2f} | {", ".join(events) or "none"} |')
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 5, figsize=(17, 6), sharex=True, sharey=True)
    for ax, (name, k_t, k_gli, p_t, p_gli) in zip(axes.ravel(), curves):
        ax.plot(k_t, k_gli, label='kinematic world (recorded)')
        ax.plot(p_t, p_gli, label='physics band (replayed)')
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    for ax in axes[:, 0]:
        ax.set_ylabel('GLI')
    for ax in axes[1]:
        ax.set_xlabel('time (s)')
    fig.suptitle('The shipped demonstrations: GLI in the kinematic world and replayed into the '
                 'physics band')
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    print(f'\nfigure: {out}')
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('checks', nargs='*', choices=('hold', 'replay'),
                        default=['hold', 'replay'])
    parser.add_argument('--figures', type=Path, default=REPO / 'docs' / 'figures')
    args = parser.parse_args()
    args.figures.mkdir(parents=True, exist_ok=True)
    if 'hold' in args.checks:
        hold(args.figures / 'physics_tension.png')
    if 'replay' in args.checks:
        replay(args.figures / 'physics_replay.png')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
