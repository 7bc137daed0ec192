"""The main job: the klwind_ros pipeline on the mock Baxter, on the embedded demonstrations.

  python -m klwind_ros.pipeline [--out DIR] [--states 2000] [--cases 1:0.20 2:0.20 ...]
                                [--no-robustness] [--seconds 13]

  1. record: mock_baxter replays a shipped demonstration (bags/demo_00) on /robot/joint_states
     at 1 kHz, its winding world publishes the band polygon on /klwind/band, and the recorder
     records both, each node in its own process over DDS; the recording is checked against
     the demonstration (every joint-state message, same positions, same order);
  2. train: the trainer turns the ten shipped demonstrations into the HMM free dynamics
     (K = 2000 by default) and writes model.npz;
  3. plan, the paper's grid: for each case (windings:H_ref, default w_ref at the single and
     double winding levels x H_ref 0.20, 0.35, 0.45 m), mock_baxter in servo mode with its
     winding world and the planner in closed loop from the demonstrations' start pose,
     recorded by the recorder (joint states, band polygons, commands);
  4. robustness (unless --no-robustness): 2:0.35 with joint-state noise, with 30 ms command
     latency, pushed mid-run; the held-out H_ref 0.30 m; and a demonstration set taught from
     another seed, recorded and trained here;
  5. baselines (unless --no-baselines): the KL policy beside replaying the demonstration
     nearest H_ref (open loop, and tracked in closed loop), per condition (grid, held-out
     H_ref, start off the demonstrations, noise, latency, a push, a band already wound
     once), in the core closed loop;
  6. report: per case the windings reached, the final GLI and |w_T - w_ref|, the hand-distance
     RMSE, compatibility events, commands clamped and any outside the URDF limits, and whether
     it meets the targets, in one table; GLI and hand distance over time for all cases as in
     the paper's Fig. 6, and the band and object at the end of each case as in Fig. 7.

With ``--world physics`` (issues 16, 29) the same stages run on the physics demonstrations
(``bags/physics_by_hand``: each wound at its own hand distance, five once with the plunge,
five twice with the valve and a second plunge) against the MuJoCo band of config/plunge.yaml
at 80 nodes / 0.5 ms, by the physics world profile (config/profiles.yaml: a model of 6000
states, 20 s a case, 40 s for two windings, each case starting as the demonstration that
starts nearest its H_ref, the robustness rows ask for one winding, to keep the job's time;
the planner reads config/planner_physics.yaml's settings from the model's header, where the
trainer wrote the profile); a case outside the hand distances the model reaches is reported
as not demonstrated, not run; the seed-100 row is replaced by the cross-world row (the model
of the kinematic demonstrations against the physics band), a row whose GLI feedback is the
``band_estimator`` node's (the joints alone, as on a real Baxter; the physics band still
decides the count reported) and a row of the held-out set (``bags/physics_by_hand_heldout``,
six from seed 100, its own model), and the baselines run
against the physics band with one winding wanted (``job.baselines.PHYSICS_CONDITIONS``). The band
sliding along the object (``slip``) is reported and is not a miss: it is not one of the
paper's compatibility events, and every physics demonstration has it.

A case that falls short of the targets is reported as such, and the exit status is then 1
(also when the replay check fails); ``results.json`` in the output folder holds every
case's measures.
The nodes run in a private ROS domain (not the one of any robot on the network) unless
``--domain-id`` is given. The last lines printed name the output folder.
"""
from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

from .core.robot.joints import RIGHT_ARM
from .data import bagio
from .data.cli import OneLineParser
from .data.training import TrainerConfig
from .job.cases import TARGETS, parse_case
from .job.main_job import (BASELINE_NOTE, ESTIMATOR_CASE, GRID, OTHER_SEED, PARALLEL_CASES,
                           PHYSICS_ROBUSTNESS, PHYSICS_STATES, PROFILES, REPO, ROBUSTNESS, Job)
from .job.processes import Watcher
from .core.band.levels import levels_text
from .job import results_doc
from .job.provenance import provenance
from .job.report import invariants, plot_cases, replay_record, replay_table, table, write_json


def main(argv=None) -> int:
    parser = OneLineParser(prog='python -m klwind_ros.pipeline',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, help='output folder (default out/main_<time>)')
    parser.add_argument('--demo', type=Path, nargs='+', default=None,
                        help='demonstration bags to replay in stage 1 (default: demo_00 of the '
                        'world\'s set)')
    parser.add_argument('--states', type=int, default=None,
                        help=f'latent states (default: the paper\'s {TrainerConfig.states}; '
                        f'with --world physics {PHYSICS_STATES}: its demonstrations are three '
                        'times as long)')
    parser.add_argument('--cases', nargs='+', default=list(GRID),
                        help='closed-loop cases windings:H_ref_m (default: the paper\'s grid, '
                        + ' '.join(GRID) + ')')
    parser.add_argument('--robustness', action=argparse.BooleanOptionalAction, default=True,
                        help='also the robustness rows: joint noise, latency, held-out H_ref, '
                        f'a push, and demonstrations from seed {OTHER_SEED} (about 6 min)')
    parser.add_argument('--baselines', action=argparse.BooleanOptionalAction, default=True,
                        help='also the KL policy beside the replay baselines, per condition, '
                        'in the core closed loop (about 1.5 min; with --world physics, one '
                        'winding wanted, about 10 min)')
    parser.add_argument('--seconds', type=float, default=None,
                        help='closed-loop run per case from the first command, s (default 13: '
                        'the horizon is 10 s; with --world physics 20: the horizon is 17 s)')
    parser.add_argument('--world', choices=('kinematic', 'physics'), default='kinematic',
                        help='kinematic: the winding world and the shipped demonstrations in '
                        'bags/; physics: a MuJoCo band (the world of config/plunge.yaml), the '
                        'physics demonstrations in bags/physics_by_hand (wound at their own '
                        'hand distance, five once, five twice; a two-winding case runs 40 s), '
                        'the band at 80 nodes / 0.5 ms, the planner settings of '
                        'config/planner_physics.yaml, and the cross-world row (the model of '
                        'the kinematic demonstrations against the physics band)')
    parser.add_argument('--rate-hz', type=float, default=TrainerConfig.rate_hz,
                        help='model rate, Hz (100; the paper recorded at 1000: the planner then '
                        'controls at 100 Hz, 10 model ticks a control tick, and its horizon, '
                        'settle and lookahead ticks are scaled to keep their durations, 10 s, '
                        '1.5 s, 0.15 s)')
    parser.add_argument('--interpolate', type=int, default=0, metavar='N',
                        help='train with N blends of each pair of neighbouring demonstrations '
                        '(the trainer\'s --interpolate; 0: none)')
    parser.add_argument('--domain-id', type=int, help='ROS domain for the nodes '
                        '(default: a private one)')
    parser.add_argument('--parallel-cases', type=int, default=None, metavar='N',
                        help='closed-loop cases over DDS run N at a time, each in a ROS domain '
                        'of its own (default 1: on 2 cores two at once let the planners fall '
                        'behind their ticks; for more cores)')
    parser.add_argument('--docs', type=Path, metavar='PAGE',
                        help='also rewrite the section main_<world> of PAGE (docs/results.md) '
                        'from this run: its records copied to results/main_<world>/ beside the '
                        'page, its figures to figures/ (python -m klwind_ros.results_page '
                        'renders the page from them again)')
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    args.provenance = provenance()          # the tree the job ran, at its start
    if args.docs is not None:
        try:
            results_doc.check_section(args.docs, f'main_{args.world}')
        except ValueError as exc:
            print(f'error: --docs: {exc}', file=sys.stderr)
            return 2
    try:
        cases = [(c, *parse_case(c)) for c in args.cases]
    except ValueError as exc:
        print(f'error: --cases: {exc}', file=sys.stderr)
        return 2
    if not 10.0 <= args.rate_hz <= 1000.0:
        print(f'error: --rate-hz: {args.rate_hz} is outside [10, 1000] (the demonstrations are '
              'recorded at 1 kHz)', file=sys.stderr)
        return 2
    physics = args.world == 'physics'
    if args.demo is None:
        args.demo = [PROFILES[args.world].demo_bags(REPO)[0]]
    if args.seconds is None:
        args.seconds = PROFILES[args.world].case_s
    if args.states is None:
        args.states = PROFILES[args.world].states
    if args.parallel_cases is None:
        args.parallel_cases = PARALLEL_CASES[args.world]
    if not 1 <= args.parallel_cases <= 3:
        print(f'error: --parallel-cases: {args.parallel_cases} is not 1, 2 or 3',
              file=sys.stderr)
        return 2
    out = args.out or Path('out') / datetime.datetime.now().strftime('main_%Y%m%d_%H%M%S')
    if out.exists() and any(out.iterdir()):
        print(f'error: {out}: exists and is not empty, not overwriting it', file=sys.stderr)
        return 2
    for demo in args.demo:
        if not (demo / 'metadata.yaml').exists():
            print(f'error: {demo}: not a bag', file=sys.stderr)
            return 2
    out.mkdir(parents=True, exist_ok=True)
    job = Job(out, args.domain_id, args.seconds, args.states, args.world, args.rate_hz,
              args.interpolate)
    t0 = time.monotonic()
    stages = 4 + bool(args.robustness) + bool(args.baselines)
    if args.robustness and not physics:
        job.start_other_seed()
    try:
        return _run(args, job, stages, cases, t0)
    finally:
        job.stop_other_seed()


def _run(args, job: Job, stages: int, cases: list, t0: float) -> int:
    out = job.out
    rows = []
    for demo in args.demo:
        print(f'[1/{stages}] {demo.name}: mock_baxter replays it while the recorder records '
              f'/robot/joint_states and /klwind/band (ROS domain {job.env["ROS_DOMAIN_ID"]}) '
              '...', flush=True)
        rows.append(job.record(demo))
    replay = [replay_record(*row[:5]) for row in rows]
    print('\n' + replay_table(replay))
    path = out / 'model.npz'
    demos = job.profile.demo_bags(REPO)
    print(f'\n[2/{stages}] train: {len(demos)} shipped {args.world} demonstrations -> {path} '
          f'({args.states} states)', flush=True)
    try:
        model = job.train(demos, path)
    except (bagio.BagError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    start = bagio.read_joint_states(demos[0], RIGHT_ARM).position[0].tolist()
    with Watcher(job.env) as job.watcher:
        grid = [dict(name=f'closed_loop_w{w}_H{h:.2f}', condition='grid', case=c,
                     model_path=path, model=model, start_right=job.case_start(demos, h))
                for c, w, h in cases]
        rows_r = PHYSICS_ROBUSTNESS if job.physics else ROBUSTNESS
        robust_tasks = [dict(name=f'robust_{k}', condition=condition, case=case,
                             model_path=path, model=model, mock_params=mock_params,
                             start_right=job.case_start(demos, parse_case(case)[1]))
                        for k, (condition, case, mock_params) in enumerate(rows_r)]
        if args.robustness and job.physics:
            robust_tasks += [job.cross_world_case(), job.estimator_case(
                path, model, job.case_start(demos, parse_case(ESTIMATOR_CASE)[1]))]
            if job.profile.heldout_demonstrations:
                robust_tasks.append(job.heldout_case())
        together = f', {args.parallel_cases} at a time' if args.parallel_cases > 1 else ''
        print(f'\n[3/{stages}] the paper\'s grid: planner and mock_baxter in closed loop'
              + together + (' (and the robustness rows with them)'
                            if args.robustness and args.parallel_cases > 1 else ''),
              flush=True)
        if args.parallel_cases > 1 and args.robustness:
            done = job.cases(grid + robust_tasks, args.parallel_cases)
            results, robust = done[:len(grid)], done[len(grid):]
        else:
            results = job.cases(grid, args.parallel_cases)
            robust = []
            if args.robustness:
                print(f'\n[4/{stages}] robustness', flush=True)
                robust = job.cases(robust_tasks, args.parallel_cases)
        if args.robustness and not job.physics:
            robust.append(job.other_seed_case())
    baseline_table = None
    if args.baselines:
        print(f'\n[{stages - 1}/{stages}] baselines: the KL policy beside replaying the nearest '
              'demonstration (open loop, and tracked), core closed loop', flush=True)
        baseline_table = job.baselines(model, start)
    print(f'\n[{stages}/{stages}] report\n')
    print(table(results + robust))
    print('\n' + invariants(results + robust, args.world))
    if baseline_table:
        print('\nBaselines (core closed loop, the same arm and world; ' + BASELINE_NOTE + '):\n')
        print(baseline_table)
    results_json = write_json(results + robust, out / 'results.json')
    ran = [r for r in results if r.series is not None]
    fig6, fig7 = plot_cases(ran, out, job.geom) if ran else (None, None)
    robust_ran = [r for r in robust if r.series is not None]
    figs_robust = plot_cases(robust_ran, out, job.geom, 'robustness') if robust_ran else ()
    missed = [r.name for r in results + robust if not r.meets_targets]
    print(f'\n{time.monotonic() - t0:.1f} s in all. Targets: the intended winding count, '
          f'|w_T - w_ref| <= {TARGETS["gli_error"]}, hand distance RMSE <= '
          f'{TARGETS["hand_rmse_m"]} m, no command outside the limits. '
          + (f'Short of them: {", ".join(missed)}.' if missed else 'All cases meet them.'))
    print(f'output folder: {out}')
    print(f'  model: {path}\n  results: {results_json}\n  Fig. 6 style: {fig6}\n'
          f'  Fig. 7 style: {fig7}')
    for fig in figs_robust:
        print(f'  robustness: {fig}')
    for row in rows:
        print(f'  replay check: {out / ("recorded_" + row[0])}, {row[5]}')
    ok = all(row[3] for row in rows) and not missed
    figures = [f.name for f in (fig6, fig7, *figs_robust) if f is not None]
    _write_run(out, args, job, model, replay, figures, time.monotonic() - t0, 0 if ok else 1,
               bool(baseline_table))
    if args.docs is not None:
        results_doc.publish(out, args.docs, f'main_{args.world}')
        print(f'  {args.docs}: section main_{args.world} rewritten from {out}')
    return 0 if ok else 1


def _write_run(out: Path, args, job: Job, model, replay: list, figures: list, seconds: float,
               code: int, baselines: bool) -> None:
    """run.json (what ran, from which commit, how long, stage 1's check: the records
    :mod:`.job.results_doc` renders) and report.md (their Markdown)."""
    meta = {**args.provenance, 'kind': results_doc.Kind.MAIN_JOB.value, 'world': args.world,
            'command': ' '.join(['python -m klwind_ros.pipeline', *args.argv]),
            'seconds': round(seconds, 1), 'exit': code, 'replay': replay, 'figures': figures,
            'model': {'states': model.n_states, 'levels': levels_text(model.levels),
                      'demonstrations': len(job.profile.demo_bags(REPO))}}
    if baselines:
        meta['baseline_note'] = BASELINE_NOTE
    tmp = out / 'run.json.tmp'
    tmp.write_text(json.dumps(meta, indent=1) + '\n')
    tmp.replace(out / 'run.json')
    (out / 'report.md').write_text(f'# The main job, {args.world} world\n\n'
                                   + results_doc.render(out))


if __name__ == '__main__':
    raise SystemExit(main())
