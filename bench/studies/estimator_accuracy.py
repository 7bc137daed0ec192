"""The band estimator against the physics band, on the shipped physics demonstrations.

  .venv/bin/python bench/studies/estimator_accuracy.py [--bags bags/physics] [--every 1]
      [--figure docs/figures/estimator_gli.png] [--json out/estimator.json]

The estimator (:class:`klwind_ros.core.band.estimator.BandEstimator`) gets the recorded joint
states only, one at a time, as the ``band_estimator`` node does; the recorded band (the
MuJoCo band the demonstrations were screened on) is the truth it never sees. Printed per
demonstration (a markdown table, the one in ``docs/estimator.md``): the true count (from the
recorded band's GLI rise over the one-winding step), the estimated count, the share of band
samples with abs(GLI_estimated - GLI_physics) <= 0.15 (all, and outside the plunges'
pointings), and the worst difference over the last second. ``--figure``: both GLI series of
one demonstration of each kind over time.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.band.estimator import BandEstimator  # noqa: E402
from klwind_ros.core.band.physics import physics_from_dict  # noqa: E402
from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.data import bagio  # noqa: E402
from klwind_ros.data.band_series import read_band_series  # noqa: E402
from klwind_ros.files import config_path  # noqa: E402

#: the GLI a wrap adds on the physics band (levels 0.85, 1.84, 2.81 at 48 nodes)
WRAP_GLI = 0.975


def score(bag: Path, geom, physics, kin, every: int = 1, vertices: int = 120) -> dict:
    """The estimator over one demonstration: series and figures (see the module docstring)."""
    joints = bagio.read_joint_states(bag, RIGHT_ARM + LEFT_ARM)
    truth = read_band_series(bag, geom, kin, joints=joints)
    rows = np.minimum(np.searchsorted(joints.stamp_ns, truth.stamp_ns),
                      len(joints.position) - 1)
    estimator = BandEstimator(geom, physics, vertices=vertices)
    t = (truth.stamp_ns - truth.stamp_ns[0]) * 1e-9
    est, pointing, scored = [], [], []
    k = 0
    for i in range(0, len(rows), every):
        # the estimator sees every joint state up to each scored band sample
        while k <= rows[i]:
            q = joints.position[k]
            right, left = kin.frame_poses(('right_gripper', 'left_gripper'), right=q[:7],
                                          left=q[7:])
            e = estimator.update(right, left)
            k += 1
        est.append(e.gli)
        pointing.append(e.pointing)
        scored.append(i)
    est, pointing = np.array(est), np.array(pointing)
    true_gli, t = truth.gli[scored], t[scored]
    err = np.abs(est - true_gli)
    last = t > t[-1] - 1.0
    return {'name': bag.name, 't_s': t.tolist(), 'gli_physics': true_gli.tolist(),
            'gli_estimated': est.tolist(), 'pointing': pointing.tolist(),
            'wraps_true': int(round((truth.gli[-1] - truth.gli[0]) / WRAP_GLI)),
            'wraps_estimated': estimator.wraps,
            'within': float(np.mean(err <= 0.15)),
            'within_level': float(np.mean(err[~pointing] <= 0.15)),
            'pointing_share': float(np.mean(pointing)),
            'worst_last_s': float(err[last].max())}


def figure(runs: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.6 * len(runs)), squeeze=False)
    for ax, run in zip(axes[:, 0], runs):
        t = np.array(run['t_s'])
        ax.plot(t, run['gli_physics'], label='physics band (truth)', color='tab:blue')
        ax.plot(t, run['gli_estimated'], label='estimator (joints only)', color='tab:orange')
        pt = np.array(run['pointing'])
        ax.fill_between(t, 0, 3.2, where=pt, color='0.85', label='pointing (a plunge)')
        ax.set_ylim(0, 3.2)
        ax.set_ylabel('GLI')
        ax.set_title(f'{run["name"]}: {run["wraps_true"]} winding(s), estimated '
                     f'{run["wraps_estimated"]}; within 0.15 in {run["within"]:.0%}')
    axes[-1, 0].set_xlabel('time, s')
    axes[0, 0].legend(loc='upper left', fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--bags', type=Path, default=REPO / 'bags' / 'physics')
    parser.add_argument('--every', type=int, default=1, help='score every n-th band sample')
    parser.add_argument('--vertices', type=int, default=120, help='polygon vertices')
    parser.add_argument('--figure', type=Path, help='PNG: both GLI series, one demo a kind')
    parser.add_argument('--json', type=Path, help='every series and figure, as JSON')
    args = parser.parse_args(argv)
    manifest = json.loads((args.bags / 'demos.json').read_text())
    geom = load_scene(config_path('scene.yaml'))
    # the tool and band the demonstrations were made with (their manifest's), as the trainer
    physics = physics_from_dict(manifest['physics'], args.bags / 'demos.json')
    kin = BaxterKinematics()
    print(f'physics band as recorded: {physics.nodes} nodes at {physics.timestep_s * 1e3:g} ms')
    print('| demo | wraps (true / estimated) | within 0.15 | within 0.15 outside the pointings'
          ' | pointing share | worst, last second |')
    print('|---|---|---|---|---|---|')
    runs = []
    for entry in manifest['demos']:
        run = score(args.bags / entry['name'], geom, physics, kin, args.every, args.vertices)
        runs.append(run)
        print(f'| {run["name"]} | {run["wraps_true"]} / {run["wraps_estimated"]} | '
              f'{run["within"]:.0%} | {run["within_level"]:.0%} | {run["pointing_share"]:.0%}'
              f' | {run["worst_last_s"]:.3f} |', flush=True)
    if args.figure:
        kinds = {}
        for run in runs:
            kinds.setdefault(run['wraps_true'], run)
        figure([kinds[k] for k in sorted(kinds)], args.figure)
        print(f'figure: {args.figure}')
    if args.json:
        args.json.write_text(json.dumps(runs))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
