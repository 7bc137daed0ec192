"""Make the demonstration set: the teacher's motions, recorded through the real path.

  python -m klwind_ros.demos [--out bags] [--count 10] [--seed 0] [--force]

For each demonstration the teacher stand-in (:mod:`klwind_ros.core.teacher`) makes a right-arm
trajectory that winds the band twice in about 10 s. It is written as a 1 kHz source bag of the
real robot's joint-state messages (17 names, plus one-name gripper messages at 10 Hz) and
replayed by mock_baxter, whose winding world publishes the band polygon. The recorder records
both over DDS in separate processes into ``<out>/demo_<k>/``. The recording logs header
stamps, writes in stamp order and compresses with zstd, so the same seed gives the same bags
byte for byte. ``<out>/demos.json`` lists seeds, parameters, winding levels and checksums.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import bagio
from .bagio import BAND_TOPIC
from .core.joints import BAXTER_JOINT_STATE_NAMES, LEFT_ARM, RIGHT_ARM
from .core.scene import load_scene
from .core.teacher import Demonstration, generate_set
from .nodeutil import config_path
from .processes import node_env, record_replay

#: Start of demonstration k: 2027-01-15 (an arbitrary fixed time) + 100 s * k.
EPOCH_NS = 1_800_000_000 * 1_000_000_000
GRIPPERS = ('l_gripper_l_finger_joint', 'r_gripper_l_finger_joint')
RECORDER = {'log_time': 'header', 'compression': 'zstd', 'wait_for_all_topics': True,
            'topics': [BAND_TOPIC]}
MOCK = {'restamp': False, 'wait_for_topics': [BAND_TOPIC]}


def write_source(demo: Demonstration, path: Path, start_ns: int) -> Path:
    """The demonstration as the robot would publish it: 17-name joint states at 1 kHz and
    the grippers alone at 10 Hz."""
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
            if i % 100 == 50:
                for gripper in GRIPPERS:
                    bag.write(bagio.JOINT_STATES_TOPIC, int(t), bagio.joint_state_message(
                        [gripper], [0.0], [0.0], [0.0], stamp_ns=int(t)))
    return path


def levels(demo: Demonstration) -> dict:
    """GLI when hooked, after the first and after the second winding (from the pauses)."""
    p = demo.params
    t_pause = p['start_hold_s'] + p['approach_s'] + p['turn1_s'] + 0.5 * p['pause_s']
    i_pause = int(np.searchsorted(demo.t_s, t_pause))
    return {'hooked': float(demo.gli[0]), 'single': float(demo.gli[i_pause]),
            'double': float(demo.gli[-1])}


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m klwind_ros.demos',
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
    args = parser.parse_args(argv)
    geom = load_scene(args.scene or config_path('scene.yaml'))
    indices = list(range(args.count)) if args.only is None else args.only
    if any(not 0 <= j < args.count for j in indices):
        print(f'error: --only {args.only}: not all in 0..{args.count - 1}', file=sys.stderr)
        return 2
    names = [f'demo_{k:02d}' for k in indices]
    existing = [n for n in names if (args.out / n).exists()]
    if existing and not args.force:
        print(f'error: {args.out / existing[0]}: exists already (use --force to replace)',
              file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()

    def progress(demo, problems):
        verdict = 'ok' if not problems else 'redone: ' + '; '.join(problems)
        print(f'  seed {demo.seed}: {demo.t_s[-1]:.1f} s, GLI {demo.gli[0]:.2f} -> '
              f'{demo.gli[-1]:.2f}, hand distance {demo.hand_distance_m.min():.2f}-'
              f'{demo.hand_distance_m.max():.2f} m: {verdict}', flush=True)

    print(f'[1/2] teaching {args.count} demonstrations from seed {args.seed}')
    demos = generate_set(args.count, geom, args.seed, progress=progress, indices=indices)
    print(f'[2/2] recording them through mock_baxter -> recorder into {args.out}/')
    env = node_env(args.domain_id)
    manifest = {'scene': geom.to_dict(), 'recorder': RECORDER, 'mock_baxter': MOCK,
                'command': 'python -m klwind_ros.demos ' + ' '.join(argv or sys.argv[1:]),
                'demos': []}
    with tempfile.TemporaryDirectory(prefix='klwind_demos_') as tmp:
        tmp = Path(tmp)
        env.setdefault('ROS_LOG_DIR', str(tmp / 'ros_log'))
        for k, name, demo in zip(indices, names, demos):
            source = write_source(demo, tmp / f'{name}_source', EPOCH_NS + k * 100_000_000_000)
            staged = record_replay(source, tmp, name, env, timeout_s=120,
                                   recorder_params=RECORDER, mock_params=MOCK)
            series = bagio.read_joint_states(staged, RIGHT_ARM)
            if not np.array_equal(series.position, demo.right):
                raise RuntimeError(f'{name}: the recording differs from the demonstration')
            if args.force and (args.out / name).exists():
                shutil.rmtree(args.out / name)
            shutil.move(str(staged), str(args.out / name))
            mcap = next((args.out / name).glob('*.mcap'))
            entry = {'name': name, 'seed': demo.seed, 'params': demo.params,
                     'gli_levels': levels(demo),
                     'hand_distance_m': [float(demo.hand_distance_m.min()),
                                         float(demo.hand_distance_m.max())],
                     'samples': int(len(demo.t_s)), 'mcap_sha256': sha256(mcap),
                     'mcap_bytes': mcap.stat().st_size}
            manifest['demos'].append(entry)
            lv = entry['gli_levels']
            print(f'  {name}: {entry["samples"]} samples, GLI levels {lv["hooked"]:.2f} / '
                  f'{lv["single"]:.2f} / {lv["double"]:.2f}, {entry["mcap_bytes"] / 1e6:.2f} MB',
                  flush=True)
    out_json = args.out / 'demos.json'
    tmp_json = out_json.with_suffix('.json.tmp')
    tmp_json.write_text(json.dumps(manifest, indent=1) + '\n')
    tmp_json.replace(out_json)
    total = sum(d['mcap_bytes'] for d in manifest['demos'])
    print(f'{len(demos)} demonstrations, {total / 1e6:.1f} MB, in {time.monotonic() - t0:.0f} s; '
          f'manifest {out_json}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
