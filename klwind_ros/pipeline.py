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

With ``--world physics`` (issue 16) the same stages run on the physics demonstrations
(``bags/physics``: five wind once with the plunge, five twice with the valve and a second
plunge) against the MuJoCo band of config/plunge.yaml, by the physics world profile
(config/profiles.yaml: a model of 6000 states, 20 s a case, 25 s for two windings, the
robustness rows ask for one winding, to keep the job's time; the planner reads
config/planner_physics.yaml's settings from the model's header, where the trainer wrote the
profile), the seed-100 row is replaced by the cross-world row
(the model of the kinematic demonstrations against the physics band) and a row whose GLI
feedback is the ``band_estimator`` node's (the joints alone, as on a real Baxter; the physics
band still decides the count reported), and the baselines run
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
import contextlib
import datetime
import os
import sys
import time
from pathlib import Path

import numpy as np

from .core.band.levels import levels_text
from .core.band.scene import load_scene
from .core.control.config import DEFAULT_RATE_HZ, TICK_SETTINGS, PlannerConfig
from .core.robot.joints import RIGHT_ARM
from .core.robot.kinematics import BaxterKinematics
from .data import bagio, model_file
from .data.band_series import BandSeries, read_band_series
from .data.cli import OneLineParser
from .files import config_path
from .data.profiles import load_profiles, world_profile
from .data.training import TrainerConfig, train
from .job.cases import (TARGETS, CaseResult, estimator_agreement, evaluate_case, parse_case,
                        refused_case)
from .job.processes import ESTIMATOR_BAND, Watcher, closed_loop, node_env, record_replay
from .job.report import invariants, plot_cases, table, write_json

REPO = Path(__file__).resolve().parents[1]
#: the world profiles (config/profiles.yaml): what belongs to each world's demonstrations
PROFILES = load_profiles()
DEMOS = PROFILES['kinematic'].demo_bags(REPO)
#: the physics demonstrations (issue 16): five wind once with the plunge, five twice
PHYSICS_DEMOS = PROFILES['physics'].demo_bags(REPO)
GRID = ('1:0.20', '2:0.20', '1:0.35', '2:0.35', '1:0.45', '2:0.45')
PUSH_RAD = [0.15, 0.0, 0.0, -0.10, 0.0, 0.0, 0.0]
#: Robustness rows (condition, case, mock_baxter parameters); the row with a demonstration
#: set from another seed is made separately (it needs its own demonstrations and model).
ROBUSTNESS = (
    ('joint-state noise 5 mrad', '2:0.35', {'position_noise_rad': 0.005}),
    ('command latency 30 ms', '2:0.35', {'command_latency_s': 0.03}),
    ('held-out H_ref 0.30 m', '2:0.30', {}),
    ('pushed at 4 s (s0 +0.15, e1 -0.10 rad)', '2:0.35',
     {'push_at_s': 4.0, 'push_rad': PUSH_RAD}),
)
OTHER_SEED = 100
#: seconds a closed-loop case runs, per world (the physics demonstrations last 16 to 19 s)
CASE_SECONDS = {name: p.case_s for name, p in PROFILES.items()}
#: --world physics, two windings: a case runs this long (config/profiles.yaml says why)
TWO_WINDING_PHYSICS_S = PROFILES['physics'].two_winding_case_s
#: --world physics: latent states (config/profiles.yaml says why 6000)
PHYSICS_STATES = PROFILES['physics'].states
#: --world physics: the robustness rows ask for the profile's count (one, to keep the time)
PHYSICS_ROBUSTNESS = tuple((c, f'{PROFILES["physics"].robustness_windings}:'
                            + case.split(':')[1], p) for c, case, p in ROBUSTNESS)
CROSS_WORLD_CASE = '2:0.35'
#: closed-loop cases over DDS at a time, per world: one on 2 cores. A physics case's planner
#: and mock_baxter each take about 0.4 of a core, its recorder 0.13: two cases at once took
#: the physics job from 8:25 to 6:09 and turned three grid rows into misses, the planners
#: falling behind their ticks (1,867 of 2,001 commands; docs/performance.md)
PARALLEL_CASES = {'kinematic': 1, 'physics': 1}
#: --world physics: the row whose GLI feedback is the band estimator's (the profile's count)
ESTIMATOR_CASE = f'{PROFILES["physics"].robustness_windings}:0.35'
BASELINE_NOTE = ('replay: the demonstration nearest H_ref played open loop, cut at its '
                 'one-winding plateau for one winding; replay-closed-loop: the same, tracked')


def plot_demo(series: BandSeries, title: str, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    joints = series.joints
    t_joint = (joints.stamp_ns - series.stamp_ns[0]) * 1e-9
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(series.t_s, series.gli, color='tab:blue')
    axes[0].set_ylabel('GLI')
    axes[0].set_title(f'{title}: a) GLI, b) hand distance, c) right arm')
    axes[1].plot(series.t_s, series.hand_distance_m, color='tab:red')
    axes[1].set_ylabel('hand distance (m)')
    for j, name in enumerate(RIGHT_ARM):
        axes[2].plot(t_joint, joints.position[:, j], label=name)
    axes[2].set_ylabel('joint position (rad)')
    axes[2].set_xlabel('time (s)')
    axes[2].legend(ncol=4, fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


class Job:
    """The main job's state: where it writes, the ROS domain of its nodes, the scene."""

    def __init__(self, out: Path, domain_id, seconds: float, states: int,
                 world: str = 'kinematic', rate_hz: float = TrainerConfig.rate_hz,
                 interpolate: int = 0) -> None:
        self.out, self.seconds, self.states, self.world = out, seconds, states, world
        self.rate_hz, self.interpolate = rate_hz, interpolate
        self.env = node_env(domain_id, out / 'ros_log')
        self.geom = load_scene(config_path('scene.yaml'))
        self.kin = BaxterKinematics()
        # the planner's tick settings kept in seconds at the model rate
        self.config = PlannerConfig().scaled_to(rate_hz)
        # a faster model is controlled at 100 Hz: the planner node cannot tick at 1 kHz
        # (docs/performance.md), and each tick advances the policy by the model ticks elapsed
        self.ticks = ({} if rate_hz == DEFAULT_RATE_HZ else
                      {**{name: getattr(self.config, name) for name in TICK_SETTINGS},
                       'control_rate_hz': min(DEFAULT_RATE_HZ, rate_hz)})
        self.watcher: Watcher | None = None
        self.profile = world_profile(world)
        self.physics = self.profile.world == 'physics'
        # mock_baxter's world: the profile's (for physics the bladed object and the fork);
        # the planner's settings come with the model (its header's profile), as they do for
        # `planner -p model:=M`
        self.world_params = {'world': self.profile.world}
        if self.profile.physics_file:
            self.world_params['physics_file'] = str(config_path(self.profile.physics_file))

    def train(self, bags, path: Path, states: int | None = None) -> model_file.TrainedModel:
        # the bags read over the cores (training.load_demos; the model is the same)
        model = train(bags, TrainerConfig(states=states or self.states, rate_hz=self.rate_hz,
                                          interpolate=self.interpolate),
                      log=lambda line: print(line, flush=True), workers=os.cpu_count() or 1)
        model_file.save(model, path)
        print(f'      model: {path} ({model.n_states} states, GLI levels '
              f'{levels_text(model.levels)})', flush=True)
        return model

    def record(self, demo: Path) -> tuple:
        """Stage 1 for one demonstration: replay, record, compare."""
        name = f'recorded_{demo.name}'
        bag = record_replay(demo, self.out, name, self.env, timeout_s=120,
                            recorder_params={'topics': [bagio.BAND_TOPIC]},
                            mock_params={'wait_for_topics': [bagio.BAND_TOPIC],
                                         **self.world_params})
        source = bagio.read_joint_states(demo, RIGHT_ARM)
        got = bagio.read_joint_states(bag, RIGHT_ARM)
        same = (len(got.position) == len(source.position)
                and np.array_equal(got.position, source.position))
        series = read_band_series(bag, self.geom, self.kin)
        plot = self.out / f'{demo.name}_gli_hand_distance.png'
        plot_demo(series, demo.name, plot)
        return demo.name, len(got.position), len(source.position), same, series, plot

    def case(self, name: str, condition: str, case: str, model_path: Path,
             model: model_file.TrainedModel, start_right, mock_params=None,
             planner_params=None, estimator: bool = False, env: dict | None = None,
             watcher: Watcher | None = None) -> CaseResult:
        """One closed-loop case over DDS, in the job's ROS domain (or ``env``'s, with its
        ``watcher``: cases run side by side each in a domain of its own)."""
        windings, hand_ref = parse_case(case)
        if windings == 2 and model.levels.get('double') is None:
            print(f'  {name}: windings:={windings} H_ref:={hand_ref} ({condition}): not run, '
                  'the demonstrations wind once (the planner refuses two)', flush=True)
            return refused_case(name, condition, windings, hand_ref,
                                'not demonstrated: no two-winding level')
        planner = planner_params or {}
        seconds = self.seconds
        # a two-winding case runs longer where the model's profile says so (the physics
        # demonstrations take twice as long to wind twice; not the cross-world row's model)
        profile = model.profile
        if windings == 2 and profile.two_winding_case_s > profile.case_s:
            seconds = max(seconds, profile.two_winding_case_s)
        print(f'  {name}: windings:={windings} H_ref:={hand_ref} ({condition}), {seconds:g} s '
              '...', flush=True)
        bag = closed_loop(model_path, self.out, name, env or self.env, seconds, start_right,
                          {**planner, 'windings': windings, 'H_ref': hand_ref, **self.ticks},
                          {**self.world_params, **(mock_params or {})},
                          watcher or self.watcher, estimator)
        result = evaluate_case(bag, name, condition, windings, hand_ref, model,
                               self.config.velocity_scale, self.geom, self.kin)
        if estimator:
            result.estimator_within, result.estimator_published = estimator_agreement(
                bag, ESTIMATOR_BAND, self.geom, self.kin)
            print(f'    {name}: the estimator\'s GLI within 0.15 of the physics band\'s: '
                  f'{result.estimator_within:.0%} of its polygons (it published for '
                  f'{result.estimator_published:.0%} of the joint states)', flush=True)
        print(f'    {name} -> {result.windings_reached} windings, GLI {result.gli_final:.3f} '
              f'(|w_T - w_ref| {result.gli_error:.3f}), hand distance RMSE '
              f'{100 * result.hand_rmse_m:.1f} cm: {result.verdict}', flush=True)
        return result

    def baselines(self, model, start) -> str:
        """The baseline table; also baselines.json in the output folder."""
        import json

        from .data.training_data import demo_tracks
        from .job.baselines import CONDITIONS, PHYSICS_CONDITIONS, compare, table
        demos = demo_tracks(self.profile.demo_bags(REPO), float(model.header['rate_hz']),
                            self.geom, self.kin)
        physics = self.profile.physics()
        conditions = PHYSICS_CONDITIONS if self.profile.baselines == 'physics' else CONDITIONS
        rows = compare(model, demos, start, conditions,
                       CASE_SECONDS[self.world], kin=self.kin,
                       progress=lambda r: print(
                           f'  {r.condition} {r.windings_wanted}:{r.hand_ref_m:.2f}: '
                           + ', '.join(f'{k} {v[0]} windings, {100 * v[2]:.1f} cm'
                                       for k, v in r.results.items()), flush=True),
                       world=self.world_params['world'], physics=physics,
                       settings=model.profile.planner)
        (self.out / 'baselines.json').write_text(json.dumps(
            [{'condition': r.condition, 'windings': r.windings_wanted, 'H_ref_m': r.hand_ref_m,
              'results': {k: {'windings_reached': v[0], 'gli_error': v[1], 'hand_rmse_m': v[2],
                              'events': r.events.get(k, [])}
                          for k, v in r.results.items()}} for r in rows], indent=1) + '\n')
        return table(rows)

    def start_other_seed(self) -> None:
        """Teach and record the demonstration set of the seed-100 row in the background
        (``python -m klwind_ros.demos --seed OTHER_SEED``, in a ROS domain of its own, at a
        lower priority): it is CPU work and DDS traffic that the closed-loop stages, paced by
        the clock, leave room for, and it was the longest stage of the job (docs/
        performance.md)."""
        import os
        import subprocess
        folder = self.out / f'demos_seed{OTHER_SEED}'
        domain = int(self.env['ROS_DOMAIN_ID'])
        env = node_env(150 + (domain - 150 + 40) % 80, self.out / 'ros_log')
        self.other_log = self.out / f'demos_seed{OTHER_SEED}.log'
        print(f'  in the background: demonstrations from seed {OTHER_SEED} -> {folder} '
              f'(ROS domain {env["ROS_DOMAIN_ID"]}, log {self.other_log})', flush=True)
        with open(self.other_log, 'w') as log:
            self.other_proc = subprocess.Popen(
                [sys.executable, '-m', 'klwind_ros.demos', '--out', str(folder), '--seed',
                 str(OTHER_SEED), '--domain-id', env['ROS_DOMAIN_ID']],
                stdout=log, stderr=subprocess.STDOUT, env=env, cwd=REPO,
                preexec_fn=lambda: os.nice(10))

    def stop_other_seed(self) -> None:
        proc = getattr(self, 'other_proc', None)
        if proc is not None and proc.poll() is None:
            proc.terminate()
            proc.wait(30)

    def cross_world_case(self) -> dict:
        """The cross-world row (:meth:`case`'s arguments): the model of the kinematic
        demonstrations (trained here, the kinematic planner settings), from their start pose,
        against the physics band."""
        path = self.out / 'model_kinematic.npz'
        print(f'  cross-world: training on the {len(DEMOS)} kinematic demonstrations -> {path}',
              flush=True)
        model = self.train(DEMOS, path, TrainerConfig.states)
        start = bagio.read_joint_states(DEMOS[0], RIGHT_ARM).position[0].tolist()
        return dict(name=f'robust_{len(PHYSICS_ROBUSTNESS)}',
                    condition='cross-world: the model of the kinematic demonstrations',
                    case=CROSS_WORLD_CASE, model_path=path, model=model, start_right=start)

    def estimator_case(self, path: Path, model: model_file.TrainedModel,
                       start_right) -> dict:
        """The robustness row of a real Baxter's feedback (:meth:`case`'s arguments): the
        planner's GLI from the ``band_estimator`` node (joint states alone), not from
        mock_baxter's band, which still decides the winding count reported."""
        return dict(name=f'robust_{len(PHYSICS_ROBUSTNESS) + 1}',
                    condition='GLI feedback from band_estimator (joints only)',
                    case=ESTIMATOR_CASE, model_path=path, model=model,
                    start_right=start_right, estimator=True)

    def cases(self, tasks: list[dict], parallel: int = 1) -> list[CaseResult]:
        """The closed-loop cases ``tasks`` (:meth:`case`'s arguments each), ``parallel`` at a
        time, each at a time in a ROS domain of its own (the job's, then others 20 apart),
        results in the order given."""
        if parallel <= 1 or len(tasks) <= 1:
            return [self.case(**t) for t in tasks]
        import queue
        import threading
        todo: queue.Queue = queue.Queue()
        for k, t in enumerate(tasks):
            todo.put((k, t))
        results: list = [None] * len(tasks)
        errors: list = []
        domain = int(self.env['ROS_DOMAIN_ID'])

        def worker(slot: int) -> None:
            # slot 0: the job's domain and watcher (the caller waits, it does not spin it)
            env = self.env if slot == 0 else node_env(150 + (domain - 150 + 20 * slot) % 80,
                                                      self.out / 'ros_log')
            try:
                with (contextlib.nullcontext(self.watcher) if slot == 0 and self.watcher
                      else Watcher(env)) as watcher:
                    while not errors:
                        try:
                            k, t = todo.get_nowait()
                        except queue.Empty:
                            return
                        results[k] = self.case(**t, env=env, watcher=watcher)
            except Exception as exc:            # noqa: BLE001 (raised below, in order)
                errors.append(exc)
        threads = [threading.Thread(target=worker, args=(slot,), daemon=True)
                   for slot in range(min(parallel, len(tasks)))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        if errors:
            raise errors[0]
        return results

    def other_seed_case(self) -> CaseResult:
        """The robustness row with another demonstration set (taught and recorded in the
        background since :meth:`start_other_seed`): train on it and run 2:0.35."""
        folder = self.out / f'demos_seed{OTHER_SEED}'
        print(f'  demonstrations from seed {OTHER_SEED}: waiting for the background job ...',
              flush=True)
        t0 = time.monotonic()
        code = self.other_proc.wait()
        if code != 0:
            raise RuntimeError(f'the demonstrations from seed {OTHER_SEED} failed (exit '
                               f'{code}), see {self.other_log}')
        print(f'    ready ({time.monotonic() - t0:.0f} s of waiting); '
              + self.other_log.read_text().strip().splitlines()[-1], flush=True)
        bags = sorted(folder.glob('demo_*'))
        path = self.out / f'model_seed{OTHER_SEED}.npz'
        model = self.train(bags, path)
        start = bagio.read_joint_states(bags[0], RIGHT_ARM).position[0].tolist()
        return self.case(f'robust_{len(ROBUSTNESS)}', f'demonstrations from seed {OTHER_SEED}',
                         '2:0.35', path, model, start)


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
                        'physics demonstrations in bags/physics (five wind once, five twice; '
                        'a two-winding case runs 25 s), the planner settings of '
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
    args = parser.parse_args(argv)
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
    print('\n| demonstration | joint states recorded | identical | band samples | GLI start '
          '-> end | winding levels reached | hand distance (m) | events |')
    print('|---|---|---|---|---|---|---|---|')
    for name, n_got, n_src, same, s, _ in rows:
        turns = int(round(s.gli[-1] - s.gli[0]))
        print(f'| {name} | {n_got} of {n_src} | {"yes" if same else "NO"} | {len(s.gli)} | '
              f'{s.gli[0]:.2f} -> {s.gli[-1]:.2f} | {turns} | {s.hand_distance_m.min():.2f}-'
              f'{s.hand_distance_m.max():.2f} | {len(s.events)} |')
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
                     model_path=path, model=model, start_right=start) for c, w, h in cases]
        rows_r = PHYSICS_ROBUSTNESS if job.physics else ROBUSTNESS
        robust_tasks = [dict(name=f'robust_{k}', condition=condition, case=case,
                             model_path=path, model=model, start_right=start,
                             mock_params=mock_params)
                        for k, (condition, case, mock_params) in enumerate(rows_r)]
        if args.robustness and job.physics:
            robust_tasks += [job.cross_world_case(), job.estimator_case(path, model, start)]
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
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
