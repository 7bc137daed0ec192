"""Frames of the lead for a second physical winding (issue 16): the planner with its GLI
feedback off, from the physics band started wound once, plunges again and ends at two
windings' GLI (docs/findings.md, "GLI feedback on and off").

  python bench/physics_second_lead.py --model M [--png docs/figures/physics_second_lead.png]

The model: the trainer's defaults on bags/physics (``python -m klwind_ros.trainer
bags/physics/demo_* -o M``); the planner: config/planner_physics.yaml, one winding, H_ref
0.35 m, feedback off; the core closed loop from demo_00's start, 20 s; eight frames.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
FRAME_TICKS = (0, 300, 500, 700, 900, 1100, 1400, 1990)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--model', type=Path, required=True)
    p.add_argument('--png', type=Path, default=Path('physics_second_lead.png'))
    args = p.parse_args(argv)
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from klwind_ros.core.band.world import make_world
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.control.controller import Controller
    from klwind_ros.core.robot.arm import SimulatedArm
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.core.simulation import simulate
    from klwind_ros.data import bagio
    from klwind_ros.files import load_poses
    from klwind_ros.data.profiles import world_profile


    from klwind_ros.data.training import profile_model
    profile = world_profile('physics')
    bags = sorted(Path(REPO / 'bags' / 'physics').glob('demo_*'))
    model, physics = profile_model(profile, args.model), profile.physics()
    start = bagio.read_joint_states(bags[0], RIGHT_ARM).position[0]
    settings = world_profile('physics').planner_settings()
    config = dataclasses.replace(PlannerConfig(), windings=1, H_ref=0.35, gli_feedback=False,
                                 **settings)
    ctrl = Controller(model, config)
    world = make_world('physics', ctrl.geom, physics, 'wound1')
    shots = []

    def on_tick(tick, controller, arm):
        if tick in FRAME_TICKS:
            band = world.band()
            shots.append((tick, world.render(400, 300, azimuth_deg=160, elevation_deg=-15,
                                             distance_m=0.5, lookat=band.mean(axis=0))))
    run = simulate(ctrl, SimulatedArm(ctrl.limits, start), world,
                   np.array(load_poses()['left_hold']), 20.0, on_tick)
    fig, axes = plt.subplots(2, 4, figsize=(16, 6))
    for ax, (tick, image) in zip(axes.flat, shots):
        ax.imshow(image)
        ax.set_title(f'{tick / 100:.1f} s, GLI {run.gli[max(tick - 1, 0)]:.2f}')
        ax.axis('off')
    fig.tight_layout()
    fig.savefig(args.png, dpi=60)
    print(f'GLI {run.gli[0]:.2f} -> {run.gli[-1]:.2f}; {args.png}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
