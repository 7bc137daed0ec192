"""The band estimator in the physics closed loop: how near the physics band it stays, and the
planner fed by it instead of the world's band (issue 33, deliver 2 and 3).

  .venv/bin/python bench/studies/estimator_closed_loop.py [--model M] [--out out/estimator]
      [--workers 2] [--band NODES TIMESTEP_S]

Every physics condition of the sweep (``all``: the grid, one and two windings x 0.20, 0.35,
0.45 m, and the physics baseline conditions), each twice in the core closed loop
(:func:`klwind_ros.core.simulation.run_model`, the planner with the model's profile):

- ``world`` feedback (the simulated band, as mock_baxter gives it): the estimator runs beside,
  on the joints the planner was given, and never feeds anything; its GLI is scored against
  the physics band's;
- ``estimator`` feedback: the planner's GLI is the estimator's (as the ``band_estimator`` node
  gives it on a real Baxter: none while a plunge's pointing is under way); the physics band
  still decides the outcome.

Printed (markdown, the tables of ``docs/estimator.md``): per run the share of ticks with
abs(GLI_estimated - GLI_physics) <= 0.15, the worst over the last second, the count estimated
against the true one; and both feedbacks' outcomes (windings, abs(w_T - w_ref), hand RMSE,
events). ``--model``: a physics model (default: the physics profile's, trained into
``--out`` once, about a minute).
"""
from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

from klwind_ros.core.band.estimator import BandEstimator  # noqa: E402
from klwind_ros.core.band.physics import Start  # noqa: E402
from klwind_ros.core.robot.joints import RIGHT_ARM  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.core.simulation import Feedback, run_model  # noqa: E402
from klwind_ros.data import bagio, model_file  # noqa: E402
from klwind_ros.files import load_poses  # noqa: E402
from klwind_ros.job.baselines import condition_config  # noqa: E402
from klwind_ros.job.sweep import SweepSpec, train_model  # noqa: E402


def one(model_path: str, index: int, feedback: str, band: tuple | None = None) -> dict:
    """Condition ``index`` of the physics sweep's list with ``feedback`` (and ``band``, (nodes,
    timestep_s) in place of the profile's): outcome and the estimator's agreement with the
    physics band over the run."""
    import dataclasses
    model = model_file.load(model_path)
    c = SweepSpec(world='physics', conditions=('all',)).condition_list()[index]
    profile = model.profile
    if band is not None:
        profile = dataclasses.replace(profile, physics=dataclasses.replace(
            profile.physics, nodes=band[0], timestep_s=band[1]))
    start = np.asarray(bagio.read_joint_states(model.header['data'][0]['bag'], RIGHT_ARM)
                       .position[0], dtype=float) + np.array(c.start_offset)
    run, ctrl = run_model(model, condition_config(model, c, model.profile.planner),
                          profile.case_seconds(c.windings),
                          world='physics', disturbance=c.disturbance, start_right=start,
                          band_start=c.band_start, physics=profile.physics,
                          feedback=feedback)
    # the estimator on the joints the planner was given (deterministic on them: with the
    # estimator's feedback, these are the GLI the planner had)
    kin = BaxterKinematics()
    left = np.asarray(load_poses()['left_hold'], dtype=float)
    estimator = BandEstimator(ctrl.geom, profile.physics, wraps=Start(c.band_start).turns)
    estimates = [estimator.update(*kin.frame_poses(('right_gripper', 'left_gripper'),
                                                   right=q, left=left)) for q in run.measured]
    estimated = np.array([e.gli for e in estimates])
    pointing = np.array([e.pointing for e in estimates])
    if feedback == Feedback.ESTIMATOR.value:
        given = ~np.isnan(run.measured_gli)
        assert np.array_equal(given, ~pointing), 'not the feedback given'
        assert np.allclose(estimated[given], run.measured_gli[given], atol=1e-9)
    # a tick's joints are those before it, when the physics band was the last tick's
    err = np.abs(estimated[1:] - run.gli[:-1])
    published = ~pointing[1:]
    last = run.t_s[:-1] > run.t_s[-1] - 1.0
    events = sorted({e for _, e in run.events})
    reached = run.windings(model.levels)
    return {'condition': c.name, 'windings_wanted': c.windings, 'H_ref_m': c.hand_ref_m,
            'band_start': c.band_start, 'feedback': feedback,
            'windings_reached': int(reached), 'gli_error': float(abs(run.gli[-1] - ctrl.w_ref_)),
            'hand_rmse_m': run.hand_rmse_m(c.hand_ref_m), 'events': events,
            'meets': bool(reached == c.windings and abs(run.gli[-1] - ctrl.w_ref_) <= 0.15
                          and not set(events) - {'slip'}),
            'within': float(np.mean(err <= 0.15)),
            'within_published': float(np.mean(err[published] <= 0.15)),
            'published': float(np.mean(published)), 'worst_last_s': float(err[last].max()),
            'count_true': int(reached), 'count_estimated': estimator.wraps,
            't_s': run.t_s.tolist(), 'gli_physics': run.gli.tolist(),
            'gli_estimated': estimated.tolist(), 'pointing': pointing.tolist()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--model', type=Path, help='a physics model (.npz)')
    parser.add_argument('--out', type=Path, default=REPO / 'out' / 'estimator')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--band', nargs=2, type=float, metavar=('NODES', 'TIMESTEP_S'),
                        help='the physics band at this resolution (default: the profile\'s)')
    args = parser.parse_args(argv)
    band = None if args.band is None else (int(args.band[0]), float(args.band[1]))
    args.out.mkdir(parents=True, exist_ok=True)
    model = args.model
    if model is None:
        from klwind_ros.data.profiles import world_profile
        states = world_profile('physics').states
        model = Path(train_model('physics', states, 0, None,
                                 str(args.out / f's{states}_seed0.npz')))
    n = len(SweepSpec(world='physics', conditions=('all',)).condition_list())
    jobs = [(str(model), i, f.value, band) for i in range(n) for f in Feedback]
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(one, *zip(*jobs)))
    (args.out / 'runs.json').write_text(json.dumps(runs))
    print(f'model {model}; physics as in its profile'
          + (f', the band {band[0]} nodes at {band[1] * 1e3:g} ms' if band else ''))
    print('| condition | case | feedback | windings | abs(w_T - w_ref) | RMSE (cm) | events '
          '| estimator within 0.15: all ticks / published | published | worst, last second '
          '| count (true / estimated) |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for r in runs:
        print(f'| {r["condition"]} | {r["windings_wanted"]}:{r["H_ref_m"]:.2f} | '
              f'{r["feedback"]} | {r["windings_reached"]} | {r["gli_error"]:.3f} | '
              f'{100 * r["hand_rmse_m"]:.1f} | {", ".join(r["events"]) or "none"} | '
              f'{r["within"]:.0%} / {r["within_published"]:.0%} | {r["published"]:.0%} | '
              f'{r["worst_last_s"]:.3f} | '
              f'{r["count_true"]} / {r["count_estimated"]} |', flush=True)
    for f in Feedback:
        met = sum(r['meets'] for r in runs if r['feedback'] == f.value)
        print(f'{f.value} feedback: {met} of {n} meet (count, abs(w_T - w_ref) <= 0.15, no '
              'event but slip)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
