"""A physics robustness row of the main job, over DDS, run N times (issue 16).

  python bench/physics_dds_count.py --model M [--row pushed] [--runs 5] [--out DIR]

The same nodes, settings and evaluation as `pipeline --world physics` (``Job.case``: the
planner with config/planner_physics.yaml, mock_baxter with the physics band, the recorder;
windings from the recorded band's GLI), for the robustness rows whose condition contains
--row, each --runs times in a row. DDS timing differs from run to run, so this counts how
often a row meets its winding target where one main job run shows one outcome. Prints a
line per run and the count per row.
"""
from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[1])
    p.add_argument('--model', type=Path, required=True,
                   help='a model of the physics demonstrations (trainer defaults on '
                   'bags/physics)')
    p.add_argument('--row', default='pushed', help='robustness rows whose condition has this')
    p.add_argument('--runs', type=int, default=5)
    p.add_argument('--out', type=Path, help='output folder (default out/dds_count_<time>)')
    p.add_argument('--domain-id', type=int)
    p.add_argument('--push-duration-s', type=float,
                   help='the push over this long (mock_baxter push_duration_s; default: the '
                   'row\'s own, a jump)')
    args = p.parse_args(argv)

    from klwind_ros.core.robot.joints import RIGHT_ARM
    from klwind_ros.data import bagio, model_file
    from klwind_ros.job.processes import Watcher
    from klwind_ros.job.main_job import CASE_SECONDS, PHYSICS_DEMOS, PHYSICS_ROBUSTNESS, Job
    rows = [r for r in PHYSICS_ROBUSTNESS if args.row in r[0]]
    if not rows:
        print(f'error: --row {args.row!r}: no robustness row has it '
              f'({[r[0] for r in PHYSICS_ROBUSTNESS]})', file=sys.stderr)
        return 2
    out = args.out or REPO / 'out' / datetime.datetime.now().strftime('dds_count_%Y%m%d_%H%M%S')
    if out.exists() and any(out.iterdir()):
        print(f'error: {out}: exists and is not empty, not overwriting it', file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    model = model_file.load(args.model)
    job = Job(out, args.domain_id, CASE_SECONDS['physics'], model.n_states, 'physics')
    start = bagio.read_joint_states(PHYSICS_DEMOS[0], RIGHT_ARM).position[0].tolist()
    counts = {}
    with Watcher(job.env) as job.watcher:
        for r, (condition, case, mock_params) in enumerate(rows):
            if args.push_duration_s is not None and 'push_at_s' in mock_params:
                mock_params = {**mock_params, 'push_duration_s': args.push_duration_s}
                condition = f'{condition}, over {args.push_duration_s:g} s'
            for k in range(args.runs):
                result = job.case(f'row{r}_run{k}', condition, case, args.model, model,
                                  start, mock_params)
                ok = result.windings_reached == result.windings_wanted
                counts.setdefault(condition, []).append(ok)
    print('\n| condition | runs with the intended windings |\n|---|---|')
    for condition, oks in counts.items():
        print(f'| {condition} | {sum(oks)} of {len(oks)} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
