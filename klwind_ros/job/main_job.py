"""The main job's settings and its state (:class:`Job`): the cases it runs over DDS, how it
records, trains and scores them. The command line and the stages' order are
:mod:`klwind_ros.pipeline`'s."""
from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..core.band.levels import levels_text
from ..core.band.physics import Resolution
from ..core.band.scene import load_scene, scene_from_dict
from ..core.control.config import DEFAULT_RATE_HZ, TICK_SETTINGS, PlannerConfig
from ..core.control.config import names as planner_names
from ..core.control.controller import reachable_hand_m
from ..core.robot.joints import LEFT_ARM, RIGHT_ARM
from ..core.robot.kinematics import BaxterKinematics
from ..data import bagio, model_file
from ..data.band_series import BandSeries, read_band_series
from ..files import config_path
from ..data.profiles import CaseStart, load_profiles, world_profile
from ..data.training import TrainerConfig, train
from .cases import CaseResult, estimator_agreement, evaluate_case, parse_case, refused_case
from .processes import ESTIMATOR_BAND, Watcher, closed_loop, node_env, record_replay

REPO = Path(__file__).resolve().parents[2]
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


def node_parameters(config: PlannerConfig, base: PlannerConfig, always=()) -> dict:
    """The planner node's parameters that make a node starting from ``base`` run ``config``:
    the settings whose values differ, and those named in ``always``."""
    return {name: getattr(config, name) for name in planner_names()
            if name in always or getattr(config, name) != getattr(base, name)}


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
        self.watcher: Watcher | None = None
        self._starts: dict = {}              # case_start's: bags -> [(hand m, right arm)]
        self.profile = world_profile(world)
        self.physics = self.profile.world == 'physics'
        # mock_baxter's world: the profile's (for physics the bladed object and the fork);
        # the planner's settings come with the model (its header's profile), as they do for
        # `planner -p model:=M`
        self.world_params = {'world': self.profile.world}
        if self.profile.physics_file:
            self.world_params['physics_file'] = str(config_path(self.profile.physics_file))
        if self.profile.band_resolution:
            self.world_params['band_resolution'] = self.profile.band_resolution

    def case_start(self, bags, hand_ref: float) -> list[float]:
        """Where a case at ``hand_ref`` starts the right arm, from the demonstrations
        ``bags`` its model was trained on: the profile's ``case_start`` (the first one's first
        pose, or the first pose of the one that starts nearest ``hand_ref``)."""
        if self.profile.case_start == CaseStart.FIRST.value:
            return bagio.read_joint_states(bags[0], RIGHT_ARM).position[0].tolist()
        key = tuple(bags)
        if key not in self._starts:          # each bag read once a job
            self._starts[key] = []
            for bag in bags:
                right = bagio.read_joint_states(bag, RIGHT_ARM).position[0]
                left = bagio.read_joint_states(bag, LEFT_ARM).position[0]
                self._starts[key].append((self.kin.hand_distance(right, left), right))
        _, right = min(self._starts[key], key=lambda s: abs(s[0] - hand_ref))
        return right.tolist()

    def model_world(self, model: model_file.TrainedModel) -> dict:
        """mock_baxter's world parameters for ``model``: the job's, at the band resolution
        the model's demonstrations were made in (a model of the earlier 48-node set runs in
        its own band). ValueError if the model's physics differs from the world's in more
        than the resolution: the mock could not build its world from parameters."""
        physics, world = model.profile.physics, self.profile.physics()
        if physics is None or world is None:
            return dict(self.world_params)       # the kinematic model of the cross-world row
        resolution = Resolution.of(physics)
        if resolution.apply(world) != physics:
            differ = [f.name for f in dataclasses.fields(physics)
                      if getattr(physics, f.name) != getattr(world, f.name)
                      and f.name not in ('nodes', 'timestep_s')]
            raise ValueError(f'the model\'s physics differs from the {self.world} world\'s '
                             f'in {", ".join(differ)}: the job cannot run it')
        return {**self.world_params, 'band_resolution': resolution.text}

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
        lo, hi = reachable_hand_m(model, scene_from_dict(model.header['scene']))
        if not lo <= hand_ref <= hi:
            print(f'  {name}: windings:={windings} H_ref:={hand_ref} ({condition}): not run, '
                  f'outside the hand distances the model reaches, [{lo:.3f}, {hi:.3f}] m (the '
                  'planner refuses it)', flush=True)
            return refused_case(name, condition, windings, hand_ref,
                                f'not demonstrated: H_ref outside the model\'s '
                                f'[{lo:.2f}, {hi:.2f}] m')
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
                          self.planner_parameters(model, windings, hand_ref, planner),
                          {**self.model_world(model), **(mock_params or {})},
                          watcher or self.watcher, estimator)
        series = read_band_series(bag, self.geom, self.kin, skip_unpaired=True)
        result = evaluate_case(bag, name, condition, windings, hand_ref, model,
                               self.config.velocity_scale, self.geom, self.kin, series=series)
        if estimator:
            result.estimator_within, result.estimator_published = estimator_agreement(
                bag, ESTIMATOR_BAND, self.geom, self.kin, series)
            print(f'    {name}: the estimator\'s GLI within 0.15 of the physics band\'s: '
                  f'{result.estimator_within:.0%} of its polygons (it published for '
                  f'{result.estimator_published:.0%} of the joint states)', flush=True)
        print(f'    {name} -> {result.windings_reached} windings, GLI {result.gli_final:.3f} '
              f'(|w_T - w_ref| {result.gli_error:.3f}), hand distance RMSE '
              f'{100 * result.hand_rmse_m:.1f} cm: {result.verdict}', flush=True)
        return result

    def planner_parameters(self, model: model_file.TrainedModel, windings: int,
                           hand_ref: float, settings: dict | None = None) -> dict:
        """The planner node's parameters for one case, built as its config: what the node
        starts from (its defaults under the model's profile) with ``settings`` (a row's own),
        the case's target and, for a model faster than 100 Hz, the default tick settings kept
        in seconds and a control rate of 100 Hz (the node cannot tick at 1 kHz,
        docs/performance.md; each tick advances the policy by the model ticks elapsed). The
        parameters are the settings that differ from where the node starts, and the target;
        a name that is no planner setting, or a value out of range, fails here, not in a
        node's log."""
        base = PlannerConfig().replace(**model.profile.planner)
        config = base
        if self.rate_hz != DEFAULT_RATE_HZ:
            config = config.replace(**{n: getattr(self.config, n) for n in TICK_SETTINGS},
                                    control_rate_hz=min(DEFAULT_RATE_HZ, self.rate_hz))
        config = config.replace(**(settings or {}), windings=windings, H_ref=hand_ref)
        return node_parameters(config, base, always=('windings', 'H_ref'))

    def baselines(self, model, start) -> str:
        """The baseline table; also baselines.json in the output folder."""
        import json

        from ..data.training_data import demo_tracks
        from .baselines import CONDITIONS, PHYSICS_CONDITIONS, compare, table, to_json
        bags = self.profile.demo_bags(REPO)
        demos = demo_tracks(bags, float(model.header['rate_hz']), self.geom, self.kin)
        physics = self.profile.physics()
        conditions = PHYSICS_CONDITIONS if self.profile.baselines == 'physics' else CONDITIONS
        # as the cases over DDS: none outside the model's reach (the planner refuses them),
        # each from the profile's start for its H_ref
        lo, hi = reachable_hand_m(model, scene_from_dict(model.header['scene']))
        skipped = sorted({c.hand_ref_m for c in conditions if not lo <= c.hand_ref_m <= hi})
        if skipped:
            print(f'  not run: H_ref {", ".join(f"{h:.2f}" for h in skipped)} m, outside the '
                  f'hand distances the model reaches, [{lo:.3f}, {hi:.3f}] m', flush=True)
        conditions = [c for c in conditions if lo <= c.hand_ref_m <= hi]
        if self.profile.case_start != CaseStart.FIRST.value:
            conditions = [dataclasses.replace(c, start_right=tuple(
                self.case_start(bags, c.hand_ref_m))) for c in conditions]
        rows = compare(model, demos, start, conditions,
                       CASE_SECONDS[self.world], kin=self.kin,
                       progress=lambda r: print(
                           f'  {r.condition} {r.windings_wanted}:{r.hand_ref_m:.2f}: '
                           + ', '.join(f'{k} {v[0]} windings, {100 * v[2]:.1f} cm'
                                       for k, v in r.results.items()), flush=True),
                       world=self.world_params['world'], physics=physics,
                       settings=model.profile.planner)
        (self.out / 'baselines.json').write_text(json.dumps(to_json(rows), indent=1) + '\n')
        return table(rows)

    def start_other_seed(self) -> None:
        """Teach and record the demonstration set of the seed-100 row in the background
        (``python -m klwind_ros.demos --seed OTHER_SEED``, in a ROS domain of its own, at a
        lower priority): it is CPU work and DDS traffic that the closed-loop stages, paced by
        the clock, leave room for, and it was the longest stage of the job (docs/
        performance.md)."""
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

    def heldout_case(self) -> dict:
        """The robustness row of the world's held-out demonstration set (:meth:`case`'s
        arguments): a model trained on it, started as :meth:`case_start` says from its
        bags."""
        bags = self.profile.heldout_bags(REPO)
        path = self.out / 'model_heldout.npz'
        print(f'  held-out set: training on the {len(bags)} demonstrations of '
              f'{self.profile.heldout_demonstrations} -> {path}', flush=True)
        model = self.train(bags, path)
        start = self.case_start(bags, parse_case(ESTIMATOR_CASE)[1])
        return dict(name=f'robust_{len(PHYSICS_ROBUSTNESS) + 2}',
                    condition=f'held-out set: {self.profile.heldout_demonstrations}',
                    case=ESTIMATOR_CASE, model_path=path, model=model, start_right=start)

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


