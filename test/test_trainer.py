"""trainer: bags -> model file; the paper's scale on the shipped demos; bad input."""
import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from klwind_ros.core.learning.hmm import reachable
from klwind_ros.core.robot.joints import BAXTER_JOINT_STATE_NAMES
from klwind_ros.data import bagio, model_file
from klwind_ros.data.training_data import bag_sha256

from conftest import REPO, train

DEMOS = sorted((REPO / 'bags').glob('demo_*'))


def run_trainer(*args, cwd=None):
    return subprocess.run([sys.executable, '-m', 'klwind_ros.trainer', *map(str, args)],
                          capture_output=True, text=True, timeout=600, cwd=cwd)


def test_small_model_round_trip(tmp_path):
    out = tmp_path / 'small.npz'
    result = run_trainer(*DEMOS[:3], '-o', out, '--states', 120, '--iterations', 4)
    assert result.returncode == 0, result.stderr
    assert 'iteration   4: log-likelihood' in result.stdout
    model = model_file.load(out)
    hmm = model.hmm
    assert 100 <= model.n_states <= 120
    assert hmm.means_.shape == (model.n_states, 14)
    with np.load(out, allow_pickle=False) as data:       # plain arrays only
        assert all(data[k].dtype != object for k in data.files)
        header = json.loads(str(data['header']))
    assert header['format'] == 'klwind_ros.model' and header['version'] == 1
    assert [d['sha256'] for d in header['data']] == [
        bag_sha256(p) for p in DEMOS[:3]]
    assert header['joint_names'][0] == 'right_s0' and header['rate_hz'] == 100.0
    history = header['training']['log_likelihood']
    assert len(history) == 4 and np.all(np.diff(history) > 0)
    lv = model.levels
    assert 2.0 < lv['single'] < 2.25 and 3.0 < lv['double'] < 3.2
    assert model.state_gli.min() < lv['single'] < lv['double'] < model.state_gli.max() + 0.05
    assert not list(tmp_path.glob('.*.tmp'))                # written atomically
    # the variance floors (0.005 rad, 0.1 rad/s): the demonstrations hold still to the last bit
    assert hmm.covars_[:, :7].min() >= 0.005 ** 2 * (1 - 1e-9)
    assert hmm.covars_[:, 7:].min() >= 0.1 ** 2 * (1 - 1e-9)
    # --inspect prints what it holds and plots
    result = run_trainer('--inspect', out, '--plot', tmp_path / 'states.png')
    assert result.returncode == 0 and 'GLI levels' in result.stdout
    assert (tmp_path / 'states.png').stat().st_size > 10_000


def test_never_overwrites_unless_forced(tmp_path):
    out = tmp_path / 'm.npz'
    out.write_bytes(b'precious')
    result = run_trainer(DEMOS[0], '-o', out, '--states', 20, '--iterations', 1)
    assert result.returncode == 2
    assert result.stderr.strip() == f'error: {out}: exists already (use --force to replace it)'
    assert out.read_bytes() == b'precious'
    result = run_trainer(DEMOS[0], '-o', out, '--states', 20, '--iterations', 1, '--force')
    assert result.returncode == 0, result.stderr
    assert model_file.load(out).n_states <= 20


def test_an_unwritable_output_is_refused_before_training(tmp_path):
    """A model path in a folder that cannot be written (or under a file) is one line at
    once, before any bag is read: no '[1/4] reading' on stdout."""
    import os
    locked = tmp_path / 'locked'
    locked.mkdir()
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    cases = [(blocker / 'm.npz', 'is not a folder')]
    if os.geteuid() != 0:                   # root writes anywhere: the mode means nothing
        locked.chmod(0o500)
        cases.append((locked / 'sub' / 'm.npz', 'cannot write in'))
    for out, words in cases:
        result = run_trainer(*DEMOS, '-o', out, '--states', 20, '--iterations', 1)
        assert result.returncode == 2 and words in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
        assert 'reading' not in result.stdout, result.stdout


def test_bags_of_two_worlds_are_refused_in_one_line(tmp_path):
    """A kinematic and a physics demonstration in one training: one line naming both bags
    and their worlds, no model; bags no manifest lists (a real robot's) are not compared."""
    import shutil
    physics = DEMOS[0].parent / 'physics' / 'demo_00'
    out = tmp_path / 'm.npz'
    result = run_trainer(DEMOS[0], physics, '-o', out, '--states', 20, '--iterations', 1)
    assert result.returncode == 2 and not out.exists()
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(DEMOS[0]) in lines[0] and str(physics) in lines[0]
    assert 'kinematic world' in lines[0] and 'physics world' in lines[0], lines[0]
    alone = tmp_path / 'real' / 'run_1'
    shutil.copytree(physics, alone)                          # no manifest beside it
    result = run_trainer(DEMOS[0], alone, '-o', out, '--states', 20, '--iterations', 1)
    assert 'two worlds' not in result.stderr


def test_paper_scale_on_the_shipped_demos(tmp_path):
    """K = 2000, 14-dim, all ten demonstrations: finishes, every state reachable (or pruned),
    no NaN, and the per-state GLI spans the single and double winding levels."""
    out = tmp_path / 'paper.npz'
    result = run_trainer(*DEMOS, '-o', out, '--states', 2000, '--iterations', 3)
    assert result.returncode == 0, result.stderr
    model = model_file.load(out)
    hmm = model.hmm
    assert model.n_states > 1600              # 1832 of the 1985 initial states here
    assert reachable(hmm).all()
    assert np.all(model.state_occupancy > 0)
    for array in (hmm.startprob_, hmm.transmat_.data, hmm.means_, hmm.covars_,
                  model.state_gli, model.state_hand_distance_m):
        assert np.all(np.isfinite(array))
    lv = model.levels
    near_single = np.abs(model.state_gli - lv['single']) < 0.05
    near_double = np.abs(model.state_gli - lv['double']) < 0.05
    assert near_single.sum() > 50 and near_double.sum() > 50
    assert model.state_gli.min() < lv['hooked'] + 0.05
    assert model.header['training']['states_pruned'] >= 0


def write_bag(path, n=300, rate_hz=100.0, names=BAXTER_JOINT_STATE_NAMES, position=None,
              stamps=None):
    with bagio.BagWriter(path) as bag:
        bag.add_topic(bagio.JOINT_STATES_TOPIC, bagio.JOINT_STATE_TYPE)
        for i in range(n):
            log_time = int(1e18 + i * 1e9 / rate_hz)     # receive times always increase
            stamp = int(stamps[i]) if stamps is not None else log_time
            p = position[i] if position is not None else np.zeros(len(names))
            bag.write(bagio.JOINT_STATES_TOPIC, log_time,
                      bagio.joint_state_message(names, p, stamp_ns=stamp))
    return path


def _bad_inputs(tmp_path):
    cases = {}
    with bagio.BagWriter(tmp_path / 'empty') as bag:
        bag.add_topic(bagio.JOINT_STATES_TOPIC, bagio.JOINT_STATE_TYPE)
    cases['empty bag'] = (tmp_path / 'empty', 'no /robot/joint_states messages')
    with bagio.BagWriter(tmp_path / 'chatter') as bag:
        bag.add_topic('/chatter', 'std_msgs/msg/String')
        bag.write('/chatter', 1, bagio.typestore().types['std_msgs/msg/String'](data='hi'))
    cases['no joint states'] = (tmp_path / 'chatter', 'no /robot/joint_states messages')
    names = [n for n in BAXTER_JOINT_STATE_NAMES if n != 'right_w2']
    cases['missing right-arm joint'] = (write_bag(tmp_path / 'no_w2', names=names),
                                        'missing right_w2')
    pos = np.zeros((300, 17))
    pos[123, 9] = np.nan
    cases['NaN positions'] = (write_bag(tmp_path / 'nan', position=pos),
                              'non-finite joint positions in message 123')
    stamps = 1e18 + np.arange(300) * 1e7
    stamps[200] -= 5e7
    cases['timestamps backwards'] = (write_bag(tmp_path / 'back', stamps=stamps),
                                     'timestamps go backwards at message 200')
    cases['shorter than a second'] = (write_bag(tmp_path / 'short', n=50),
                                      'less than 1 s')
    data = next(DEMOS[0].glob('*.mcap')).read_bytes()
    (tmp_path / 'truncated.mcap').write_bytes(data[:len(data) // 2])
    cases['truncated mcap'] = (tmp_path / 'truncated.mcap', 'truncated.mcap')
    (tmp_path / 'notes.txt').write_text('not a bag')
    cases['not a bag'] = (tmp_path / 'notes.txt', 'notes.txt: not a bag')
    cases['no band polygons'] = (write_bag(tmp_path / 'noband'), 'no /klwind/band')
    return cases


def test_bad_input_one_line_error_and_no_output(tmp_path):
    for label, (bag, message) in _bad_inputs(tmp_path).items():
        out = tmp_path / f'{label.replace(" ", "_")}.npz'
        result = run_trainer(DEMOS[0], bag, '-o', out, '--states', 20, '--iterations', 1)
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2, (label, result.stderr)
        assert len(lines) == 1 and lines[0].startswith('error: '), (label, result.stderr)
        assert message in lines[0], (label, lines[0])
        assert not out.exists(), label
        assert not list(tmp_path.glob('.*.tmp')), label


def test_model_file_checks(tmp_path):
    out = tmp_path / 'm.npz'
    assert run_trainer(DEMOS[0], '-o', out, '--states', 20, '--iterations', 1).returncode == 0
    with np.load(out) as data:
        arrays = {k: data[k] for k in data.files}
    broken = dict(arrays, transmat_data=arrays['transmat_data'] * 1.5)
    np.savez(tmp_path / 'bad_rows.npz', **broken)
    with pytest.raises(ValueError, match='bad_rows.npz: transmat rows must sum to 1'):
        model_file.load(tmp_path / 'bad_rows.npz')
    header = json.loads(str(arrays['header']))
    np.savez(tmp_path / 'future.npz', **dict(arrays, header=np.array(json.dumps(
        dict(header, version=99)))))
    with pytest.raises(ValueError, match='version 99 is not supported'):
        model_file.load(tmp_path / 'future.npz')
    np.savez(tmp_path / 'pickled.npz', header=np.array([{'a': 1}], dtype=object))
    with pytest.raises(ValueError, match='pickled.npz: not a klwind_ros model file'):
        model_file.load(tmp_path / 'pickled.npz')
    shutil.copy(out, tmp_path / 'copy.npz')
    assert model_file.load(tmp_path / 'copy.npz').n_states == model_file.load(out).n_states


@pytest.mark.parametrize('states', [10, 20])
def test_trains_at_the_state_counts_that_once_overflowed(tmp_path, states):
    """On the shipped demonstrations, 10 and 20 states overflowed the backward pass and then
    failed with 'sample 0 is impossible' (issue 12)."""
    train(tmp_path / 'm.npz', states, 4)
    model = model_file.load(tmp_path / 'm.npz')
    assert np.all(np.isfinite(model.hmm.means_)) and model.n_states >= states // 2


def test_a_torn_bag_says_recover_and_unpaired_polygons_are_counted(tmp_path):
    """A demonstration cut in half (a killed recording): one line that points to
    bag_tool recover. A polygon without its joint state: left out and counted, the rest
    trains."""
    import shutil
    torn = tmp_path / 'torn'
    shutil.copytree(DEMOS[0], torn)
    mcap = next(torn.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[:mcap.stat().st_size // 2])
    result = subprocess.run([sys.executable, '-m', 'klwind_ros.trainer', str(torn), '-o',
                             str(tmp_path / 'm.npz'), '--states', '20'], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 2 and 'bag_tool recover' in result.stderr
    assert result.stderr.count('\n') == 1 and not (tmp_path / 'm.npz').exists()
    from klwind_ros.core.band.scene import load_scene
    from klwind_ros.data.training_data import load_demo
    bag = tmp_path / 'unpaired'
    from klwind_ros.data.band_series import STAMP_TOLERANCE_NS, read_band_series
    geom = load_scene(REPO / 'config' / 'scene.yaml')
    lost = int(read_band_series(DEMOS[0], geom).stamp_ns[50])     # a band sample's stamp
    with bagio.BagWriter(bag) as out:
        out.add_topic(bagio.JOINT_STATES_TOPIC, bagio.JOINT_STATE_TYPE)
        out.add_topic(bagio.BAND_TOPIC, 'geometry_msgs/msg/PolygonStamped')
        for m in bagio.iter_messages(DEMOS[0], [bagio.JOINT_STATES_TOPIC, bagio.BAND_TOPIC]):
            if m.topic == bagio.BAND_TOPIC:
                out.write_raw(m.topic, m.log_time_ns, m.raw)
            elif abs(m.msg.header.stamp.sec * 10 ** 9 + m.msg.header.stamp.nanosec - lost) \
                    > STAMP_TOLERANCE_NS:
                out.write_raw(m.topic, m.log_time_ns, m.raw)
    # the joint states within the pairing tolerance of one polygon lost (11 at 1 kHz): that
    # polygon is left out, its neighbours 10 ms away keep theirs
    demo = load_demo(bag, 100.0, geom)
    assert demo.unpaired_polygons == 1 and demo.gli is not None


@pytest.mark.parametrize('value', ['-1', '10'])
def test_interpolate_out_of_range_is_one_line(tmp_path, value):
    out = tmp_path / 'm.npz'
    result = run_trainer(DEMOS[0], '-o', out, '--states', 20, '--interpolate', value)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr
    assert lines[0].startswith('error: --interpolate must be an integer in 0..9'), lines[0]
    assert not out.exists()


def test_the_bags_read_in_parallel_give_the_same_model_and_the_same_error(tmp_path):
    """--workers: the bags read by spawned processes give the model of reading them one after
    the other, array for array, and a bad bag among them the same one-line error."""
    outs = []
    for workers in (1, 2):
        out = tmp_path / f'w{workers}.npz'
        result = run_trainer(*DEMOS[:3], '-o', out, '--states', 60, '--iterations', 2,
                             '--workers', workers)
        assert result.returncode == 0, result.stderr
        outs.append(np.load(out, allow_pickle=False))
    assert outs[0].files == outs[1].files
    for key in outs[0].files:
        if key != 'header':
            np.testing.assert_array_equal(outs[0][key], outs[1][key], err_msg=key)
    bad = tmp_path / 'not_a_bag'
    bad.mkdir()
    errors = []
    for workers in (1, 2):
        result = run_trainer(DEMOS[0], bad, DEMOS[1], '-o', tmp_path / f'bad{workers}.npz',
                             '--workers', workers)
        assert result.returncode == 2 and not (tmp_path / f'bad{workers}.npz').exists()
        errors.append(result.stderr.strip())
    assert errors[0] == errors[1] and str(bad) in errors[0], errors
    assert len(errors[0].splitlines()) == 1
    result = run_trainer(*DEMOS[:2], '-o', tmp_path / 'w0.npz', '--workers', 0)
    assert result.returncode == 2 and '--workers 0' in result.stderr
