"""The second demonstrator's set, trained and evaluated; and the two styles crossed (issue 11).

  .venv/bin/python bench/second_demonstrator.py HUMAN_BAGS_DIR [--model-b model_b.npz]
      [--workers 2] [--json out.json]

HUMAN_BAGS_DIR holds a set made by ``python -m klwind_ros.demos --style human`` (varied
starts, speeds, pauses, drifting height, tremor; teach/human.py). Model A is the
default model (the shipped, scripted demonstrations); model B is trained on the human set
with the trainer's defaults (or read from --model-b). Core closed loop, KL policy, 13 s:

* each model on the paper's grid and on held-out H_ref (0.25, 0.30, 0.39, 0.41 m, two
  windings), from its own demonstrations' starts (B: the k-th case from the start of the
  k-th human demonstration, since there is no common one);
* crossed: 2:0.35 from each of the other style's start poses.

A case outside the range a model can reach is reported as refused (the planner refuses it).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

GRID = [(w, h) for h in (0.20, 0.35, 0.45) for w in (1, 2)]
HELD_OUT = [(2, h) for h in (0.25, 0.30, 0.39, 0.41)]
_MODELS = {}


def _model(path: str | None):
    if path not in _MODELS:
        from klwind_ros.data import model_file
        from klwind_ros.data.default_model import default_model
        _MODELS[path] = (model_file.load(path) if path
                         else default_model(log=lambda line: None)[0])
    return _MODELS[path]


def run_case(args) -> dict:
    from klwind_ros.core.control.config import PlannerConfig
    from klwind_ros.core.simulation import run_model
    from klwind_ros.job.cases import TARGETS
    label, path, condition, windings, hand_ref, start, start_name, settings = args
    model = _model(path)
    row = {'model': label, 'condition': condition, 'windings': windings, 'H_ref_m': hand_ref}
    try:
        run, ctrl = run_model(model, PlannerConfig(windings=windings, H_ref=hand_ref,
                                                   **settings),
                              start_right=np.asarray(start))
    except ValueError as exc:
        return {**row, 'refused': str(exc)}
    reached, error = run.windings(model.levels), float(abs(run.gli[-1] - ctrl.w_ref_))
    rmse = run.hand_rmse_m(hand_ref)
    final = float(np.median(run.hand_m[-int(3 * float(model.header['rate_hz'])):]))
    return {**row, 'reached': int(reached), 'gli_error': error, 'hand_rmse_m': rmse,
            'final_hand_m': final, 'start': start_name,
            'meets': bool(reached == windings and error <= TARGETS['gli_error']
                          and rmse <= TARGETS['hand_rmse_m'])}


def starts(bags) -> list[list[float]]:
    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio
    return [bagio.read_joint_states(b, RIGHT_ARM).position[0].tolist() for b in bags]


def winding_distances(bags) -> list[float]:
    """Each demonstration's hand distance at its end (median of the last 3 s), m."""
    from klwind_ros.core.band.scene import load_scene
    from klwind_ros.files import config_path
    from klwind_ros.data.interpolation import end_hand_distance
    from klwind_ros.data.training_data import load_demo
    geom = load_scene(config_path('scene.yaml'))
    return [end_hand_distance(load_demo(b, 100.0, geom)) for b in bags]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('human_bags', type=Path)
    parser.add_argument('--model-b', type=Path, help='model trained on the human set')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--json', type=Path)
    parser.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                        help='planner settings beside the defaults, e.g. hand_shift_max_m=0')
    args = parser.parse_args()
    from klwind_ros.data import model_file
    from klwind_ros.files import load_poses
    from klwind_ros.data.training import TrainerConfig, train
    human = sorted(args.human_bags.glob('demo_*'))
    if not human:
        print(f'error: {args.human_bags}: no demo_* bags', file=sys.stderr)
        return 2
    path_b = args.model_b
    if path_b is None:
        path_b = args.human_bags / 'model_b.npz'
        if not path_b.exists():
            print(f'training model B on {len(human)} human demonstrations -> {path_b}')
            model_file.save(train(human, TrainerConfig(), log=lambda line: None), path_b)
    _model(None)
    start_a = load_poses()['start_right']
    starts_b = starts(human)
    from klwind_ros.data.cli import parse_settings
    settings = parse_settings(args.set)
    jobs = []
    ends_b = winding_distances(human)
    names_b = [f'human {k} (winds at {h:.2f})' for k, h in enumerate(ends_b)]
    for label, path, own, names in (('A (scripted)', None, [start_a], ['scripted']),
                                    ('B (human)', str(path_b), starts_b, names_b)):
        for k, (w, h) in enumerate(GRID):
            jobs.append((label, path, 'grid', w, h, own[k % len(own)], names[k % len(own)]))
        for k, (w, h) in enumerate(HELD_OUT):
            j = (k + len(GRID)) % len(own)
            jobs.append((label, path, 'held-out H_ref', w, h, own[j], names[j]))
    for k, s in enumerate(starts_b):
        jobs.append(('A (scripted)', None, 'crossed', 2, 0.35, s, names_b[k]))
    jobs.append(('B (human)', str(path_b), 'crossed', 2, 0.35, start_a, 'scripted'))
    t0 = time.monotonic()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(run_case, [job + (settings,) for job in jobs]))
    print(f'{len(rows)} runs in {time.monotonic() - t0:.0f} s\n')
    print('| model | condition | case | start of | windings reached | abs(w_T - w_ref) | RMSE '
          '(cm) | final hand distance (m) | verdict |')
    print('|---|---|---|---|---|---|---|---|---|')
    for r in rows:
        case = f'{r["windings"]}:{r["H_ref_m"]:.2f}'
        if 'refused' in r:
            print(f'| {r["model"]} | {r["condition"]} | {case} | - | - | - | - | - | refused: '
                  f'{r["refused"].split(": ", 1)[-1]} |')
            continue
        print(f'| {r["model"]} | {r["condition"]} | {case} | {r["start"]} | {r["reached"]} | '
              f'{r["gli_error"]:.3f} | {100 * r["hand_rmse_m"]:.1f} | {r["final_hand_m"]:.3f} | '
              f'{"meets the targets" if r["meets"] else "short"} |')
    for label in ('A (scripted)', 'B (human)'):
        mine = [r for r in rows if r['model'] == label]
        print(f'\n{label}: {sum(r.get("meets", False) for r in mine)} of {len(mine)} meet the '
              f'targets, {sum("refused" in r for r in mine)} refused')
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
