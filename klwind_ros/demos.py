"""Make the demonstration set: the teacher's motions, recorded through the real path.

  python -m klwind_ros.demos [--out bags] [--count 10] [--seed 0] [--force]
  python -m klwind_ros.demos --world physics --out bags/physics     (the physics set)
  python -m klwind_ros.demos --world physics --by-hand --band-resolution 80@0.5 \
      --out bags/physics_by_hand                                      (wound at their own H)

For each demonstration the teacher stand-in (:mod:`klwind_ros.core.teacher`) makes a right-arm
trajectory that winds the band twice in about 10 s. It is written as a 1 kHz source bag of the
real robot's joint-state messages (17 names, plus one-name gripper messages at 10 Hz) and
replayed by mock_baxter, whose winding world publishes the band polygon. The recorder records
both over DDS in separate processes into ``<out>/demo_<k>/``. The recording logs header
stamps, writes in stamp order and compresses with zstd, so the same seed gives the same bags
byte for byte. ``<out>/demos.json`` lists seeds, parameters, winding levels and checksums.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .core.band.levels import levels_text, series_levels
from .core.band.scene import load_scene
from .core.band.world import WorldKind
from .core.robot.joints import BAXTER_JOINT_STATE_NAMES, LEFT_ARM, RIGHT_ARM
from .teach.stirring import Demonstration
from .teach.teacher import Style, generate_set
from .data import bagio
from .data.bagio import BAND_TOPIC, VERTEX_QUANTUM_M
from .data.cli import OneLineParser
from .files import config_path
from .job.processes import node_env, record_replay

#: Start of demonstration k: 2027-01-15 (an arbitrary fixed time) + 100 s * k.
EPOCH_NS = 1_800_000_000 * 1_000_000_000
GRIPPERS = ('l_gripper_l_finger_joint', 'r_gripper_l_finger_joint')
RECORDER = {'log_time': 'header', 'compression': 'zstd', 'wait_for_all_topics': True,
            'topics': [BAND_TOPIC]}
MOCK = {'restamp': False, 'wait_for_topics': [BAND_TOPIC]}
#: Source bags are replayed this much faster than recorded (the same bytes as at 1: the
#: recorder logs header stamps; mock_baxter replays up to about 2.5 kHz on the 2-core machine).
RATE_FACTOR = 2.0


def write_source(demo: Demonstration, path: Path, start_ns: int) -> Path:
    """The demonstration as the robot would publish it: 17-name joint states at its rate
    (the scripted teacher's 1 kHz, the physics teacher's 100 Hz) and the grippers alone at
    10 Hz."""
    every = max(int(round(0.1 / float(demo.t_s[1] - demo.t_s[0]))), 1)
    index = {n: i for i, n in enumerate(BAXTER_JOINT_STATE_NAMES)}
    right = [index[n] for n in RIGHT_ARM]
    left = [index[n] for n in LEFT_ARM]
    position = np.zeros(len(BAXTER_JOINT_STATE_NAMES))
    velocity = np.zeros_like(position)
    position[left] = demo.left
    t_ns = start_ns + np.round(demo.t_s * 1e9).astype(np.int64)
    with bagio.BagWriter(path) as bag:
        bag.add_topic(bagio.JOINT_STATES_TOPIC, bagio.JOINT_STATE_TYPE)
        for i, t in enumerate(t_ns):
            position[right] = demo.right[i]
            velocity[right] = demo.right_velocity[i]
            bag.write(bagio.JOINT_STATES_TOPIC, int(t), bagio.joint_state_message(
                BAXTER_JOINT_STATE_NAMES, position, velocity, np.zeros_like(position),
                stamp_ns=int(t)))
            if i % every == every // 2:
                for gripper in GRIPPERS:
                    bag.write(bagio.JOINT_STATES_TOPIC, int(t), bagio.joint_state_message(
                        [gripper], [0.0], [0.0], [0.0], stamp_ns=int(t)))
    return path


def check_band(bag: Path, demo: Demonstration, name: str) -> None:
    """The band polygons mock_baxter published while it replayed ``demo`` are the ones the
    teacher's screening simulated (to the polygons' 0.12 mm grid): what was screened is what
    was recorded. RuntimeError if not."""
    recorded = [np.array([[p.x, p.y, p.z] for p in m.msg.polygon.points])
                for m in bagio.iter_messages(bag, [BAND_TOPIC])]
    if len(recorded) != len(demo.band):
        raise RuntimeError(f'{name}: {len(recorded)} band polygons recorded, the teacher '
                           f'simulated {len(demo.band)}')
    off = float(np.max(np.abs(np.array(recorded) - demo.band)))
    if off > VERTEX_QUANTUM_M:
        raise RuntimeError(f'{name}: the recorded band is {off * 1000:.2f} mm off the band the '
                           'teacher screened')


def levels(demo: Demonstration) -> dict:
    """GLI when hooked, after the first and after the second winding (the one rule of
    :mod:`klwind_ros.core.band.levels`)."""
    return series_levels(demo.t_s, demo.gli)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def make_set(out: Path, count: int = 10, seed: int = 0, indices=None, scene: Path | None = None,
             force: bool = False, domain_id: int | None = None, command: str = '',
             rate_factor: float = RATE_FACTOR, style: Style = Style.SCRIPTED,
             world: WorldKind = WorldKind.KINEMATIC, physics_file: Path | None = None,
             by_hand: bool = False, band_resolution: str = '') -> dict:
    """Teach ``count`` demonstrations from ``seed`` (only ``indices`` if given), record them
    through mock_baxter and the recorder into ``out/demo_<k>/`` and write
    ``out/demos.json``; returns the manifest. Raises FileExistsError for an existing
    demonstration (unless ``force``) and RuntimeError when a recording differs.

    ``rate_factor`` replays the source bags that much faster than recorded: the recorder
    logs header stamps and the band world follows the bag's own time, so the bags are the
    same bytes at any speed at which nothing is lost (and a loss is caught: every recording
    is compared with its demonstration).

    ``world`` physics: the physics teacher (:mod:`klwind_ros.teach.plunge_teacher`)
    teaches with the plunge (the first half of the set once, the second half twice, with the
    valve and the second plunge) in the physics world of ``physics_file`` (default
    config/plunge.yaml), mock_baxter replays in that world, and every recorded band polygon
    is compared with the one the teacher's screening simulated. ``by_hand``: the manoeuvre at
    each demonstration's own hand distance (the file's ``by_hand:`` tables, issue 29);
    ``band_resolution`` ('80@0.5'): the band at that resolution, in the teacher's screening
    and in mock_baxter's replay alike."""
    scene = Path(scene or config_path('scene.yaml'))
    geom = load_scene(scene)
    world = WorldKind(world)
    physics_file = Path(physics_file or config_path('plunge.yaml'))
    indices = list(range(count)) if indices is None else list(indices)
    if any(not 0 <= j < count for j in indices):
        raise ValueError(f'--only {indices}: not all in 0..{count - 1}')
    names = [f'demo_{k:02d}' for k in indices]
    existing = [n for n in names if (out / n).exists()]
    if existing and not force:
        raise FileExistsError(f'{out / existing[0]}: exists already (use --force to replace)')
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()

    def progress(demo, problems):
        verdict = 'ok' if not problems else 'redone: ' + '; '.join(problems)
        print(f'  seed {demo.seed}: {demo.t_s[-1]:.1f} s, GLI {demo.gli[0]:.2f} -> '
              f'{demo.gli[-1]:.2f}, hand distance {demo.hand_distance_m.min():.2f}-'
              f'{demo.hand_distance_m.max():.2f} m: {verdict}', flush=True)

    print(f'[1/2] teaching {count} demonstrations from seed {seed} ({world.value} world)')
    mock = {**MOCK, 'rate_factor': float(rate_factor)}
    manifest = {'scene': geom.to_dict(), 'recorder': RECORDER, 'mock_baxter': MOCK}
    if world is not WorldKind.PHYSICS and (by_hand or band_resolution):
        raise ValueError('--by-hand and --band-resolution need --world physics')
    if world is WorldKind.PHYSICS:
        from .core.band.physics import Resolution
        from .teach import plunge_teacher
        from .teach.plunge import load_winding, load_winding_by_hand
        from .files import load_poses
        physics, winding = load_winding(physics_file, scene)
        if band_resolution:
            try:
                physics = Resolution.parse(band_resolution).apply(physics)
            except ValueError as exc:
                raise ValueError(f'--band-resolution: {exc}') from None
        at_hand = load_winding_by_hand(physics_file) if by_hand else None
        poses = load_poses()
        demos = plunge_teacher.generate_set(count, geom, physics, winding, poses['left_hold'],
                                            poses['start_right'], seed, progress=progress,
                                            indices=indices, by_hand=at_hand)
        mock.update(world='physics', scene_file=str(scene), physics_file=str(physics_file))
        if band_resolution:
            mock['band_resolution'] = band_resolution
        manifest.update(style='plunge_by_hand' if by_hand else 'plunge', world=world.value,
                        mock_baxter={**mock, 'scene_file': scene.name,
                                     'physics_file': physics_file.name},
                        physics=dataclasses.asdict(physics),
                        winding=dataclasses.asdict(winding))
        if at_hand is not None:
            manifest['winding_by_hand'] = dataclasses.asdict(at_hand)
    else:
        demos = generate_set(count, geom, seed, progress=progress, indices=indices,
                             style=style)
        manifest['style'] = Style(style).value
    manifest.update(command=command, demos=[])
    print(f'[2/2] recording them through mock_baxter -> recorder into {out}/')
    env = node_env(domain_id)
    with tempfile.TemporaryDirectory(prefix='klwind_demos_') as tmp:
        tmp = Path(tmp)
        env.setdefault('ROS_LOG_DIR', str(tmp / 'ros_log'))
        for k, name, demo in zip(indices, names, demos):
            source = write_source(demo, tmp / f'{name}_source', EPOCH_NS + k * 100_000_000_000)
            staged = record_replay(source, tmp, name, env, timeout_s=120,
                                   recorder_params=RECORDER, mock_params=mock)
            series = bagio.read_joint_states(staged, RIGHT_ARM)
            if not np.array_equal(series.position, demo.right):
                raise RuntimeError(f'{name}: the recording differs from the demonstration')
            if demo.band is not None:
                check_band(staged, demo, name)
            if force and (out / name).exists():
                shutil.rmtree(out / name)
            shutil.move(str(staged), str(out / name))
            mcap = next((out / name).glob('*.mcap'))
            entry = {'name': name, 'seed': demo.seed, 'params': demo.params,
                     'gli_levels': levels(demo),
                     'hand_distance_m': [float(demo.hand_distance_m.min()),
                                         float(demo.hand_distance_m.max())],
                     'samples': int(len(demo.t_s)), 'mcap_sha256': sha256(mcap),
                     'mcap_bytes': mcap.stat().st_size}
            if demo.band is not None:          # the physics band's, all of them
                entry['events'] = sorted({e for _, e in demo.events})
            manifest['demos'].append(entry)
            lv = entry['gli_levels']
            print(f'  {name}: {entry["samples"]} samples, GLI levels {levels_text(lv)}, '
                  f'{entry["mcap_bytes"] / 1e6:.2f} MB',
                  flush=True)
    out_json = out / 'demos.json'
    tmp_json = out_json.with_suffix('.json.tmp')
    tmp_json.write_text(json.dumps(manifest, indent=1) + '\n')
    tmp_json.replace(out_json)
    total = sum(d['mcap_bytes'] for d in manifest['demos'])
    print(f'{len(demos)} demonstrations, {total / 1e6:.1f} MB, in {time.monotonic() - t0:.0f} s; '
          f'manifest {out_json}')
    return manifest


def main(argv=None) -> int:
    parser = OneLineParser(prog='python -m klwind_ros.demos',
                                     description=__doc__.split('\n\n')[1])
    parser.add_argument('--out', type=Path, default=Path('bags'), help='folder for the bags')
    parser.add_argument('--count', type=int, default=10, help='number of demonstrations')
    parser.add_argument('--seed', type=int, default=0, help='first seed tried')
    parser.add_argument('--scene', type=Path, default=None, help='scene YAML (default: '
                        'config/scene.yaml)')
    parser.add_argument('--only', type=int, nargs='+', metavar='J',
                        help='make only these members of the set (demo_J), the first from '
                        '--seed: the seed demos.json lists for demo_J remakes it')
    parser.add_argument('--force', action='store_true', help='replace existing demo bags')
    parser.add_argument('--domain-id', type=int, help='ROS domain (default: a private one)')
    parser.add_argument('--rate-factor', type=float, default=RATE_FACTOR,
                        help='replay the source bags this many times faster than recorded '
                        f'(default {RATE_FACTOR:g}: the same bytes as at 1; a recording that '
                        'lost a message is refused)')
    parser.add_argument('--style', choices=[s.value for s in Style], default='scripted',
                        help='the teacher: scripted (one start pose, steady stirring, the hand '
                        'distances stratified over the range) or human (varied start, speed, '
                        'pauses, drifting height, tremor; teach/human.py)')
    parser.add_argument('--world', choices=[k.value for k in WorldKind], default='kinematic',
                        help='kinematic: the winding world (the teacher of --style); physics: '
                        'the physics teacher winds a MuJoCo band with the plunge (the first '
                        'half of the set once, the rest twice) '
                        '(teach/plunge_teacher.py), each demonstration screened on the '
                        'physics events, mock_baxter replaying in the same world')
    parser.add_argument('--physics-file', type=Path, default=None,
                        help='with --world physics: the plunge and its physics: overrides '
                        '(default: config/plunge.yaml)')
    parser.add_argument('--by-hand', action='store_true',
                        help='with --world physics: each demonstration winds from a home at its '
                        'own hand distance, drawn over the range the physics file\'s by_hand: '
                        'tables hold (issue 29), and holds there')
    parser.add_argument('--band-resolution', default='', metavar='NODES@MS',
                        help='with --world physics: the band at this resolution (80@0.5: 80 '
                        'nodes at 0.5 ms) in the screening and the replay; default the files\'')
    args = parser.parse_args(argv)
    if not 0.1 <= args.rate_factor <= 10:
        print(f'error: --rate-factor: {args.rate_factor} is outside [0.1, 10]', file=sys.stderr)
        return 2
    try:
        make_set(args.out, args.count, args.seed, args.only, args.scene, args.force,
                 args.domain_id,
                 'python -m klwind_ros.demos ' + ' '.join(sys.argv[1:] if argv is None else argv),
                 args.rate_factor, Style(args.style), WorldKind(args.world), args.physics_file,
                 args.by_hand, args.band_resolution)
    except (ValueError, FileExistsError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
