"""The shipped demonstrations in bags/: compatible, continuous, two windings, reproducible."""
import hashlib
import json
import os

import numpy as np
import pytest

from klwind_ros.core.band.scene import load_scene
from klwind_ros.core.robot.joints import LEFT_ARM, RIGHT_ARM
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.data.band_series import read_band_series
from klwind_ros.files import config_path

from conftest import REPO

BAGS = REPO / 'bags'
MANIFEST = json.loads((BAGS / 'demos.json').read_text())
NAMES = [d['name'] for d in MANIFEST['demos']]


@pytest.fixture(scope='module')
def kin():
    return BaxterKinematics()


@pytest.fixture(scope='module')
def recorded(kin):
    """Per demo: joints, band polygons and the GLI series computed from them."""
    geom = load_scene(config_path('scene.yaml'))
    return {name: read_band_series(BAGS / name, geom, kin) for name in NAMES}


def test_manifest_lists_ten_demos_with_their_checksums():
    assert len(NAMES) == 10
    total = 0
    for entry in MANIFEST['demos']:
        mcap = next((BAGS / entry['name']).glob('*.mcap'))
        assert hashlib.sha256(mcap.read_bytes()).hexdigest() == entry['mcap_sha256']
        total += mcap.stat().st_size
    assert total < 10e6                                     # a few MB in all
    assert load_scene(config_path('scene.yaml')).to_dict() == MANIFEST['scene']


def test_recorded_at_1khz_with_band_at_100hz(recorded):
    for name, rec in recorded.items():
        t = rec.joints.log_time_ns
        dt = np.diff(t) * 1e-9
        assert np.allclose(dt, 1e-3, atol=1e-6), name
        assert 9.4 < (t[-1] - t[0]) * 1e-9 < 10.6, name
        assert np.allclose(np.diff(rec.t_s), 0.01, atol=1.5e-3), name
        assert rec.joints.skipped > 0                   # the one-name gripper messages


def test_every_joint_within_limits_and_speed(recorded, kin):
    for side, names in (('right', RIGHT_ARM), ('left', LEFT_ARM)):
        lim = kin.arm_limits(side)
        for name, rec in recorded.items():
            cols = [(RIGHT_ARM + LEFT_ARM).index(n) for n in names]
            q = rec.joints.position[:, cols]
            v = rec.joints.velocity[:, cols]
            assert np.all(lim.contains(q)), (name, side)
            assert np.all(np.abs(v) <= lim.velocity), (name, side)


def test_gli_continuous_two_levels_and_no_events(recorded):
    singles, doubles = [], []
    for entry in MANIFEST['demos']:
        rec = recorded[entry['name']]
        g = rec.gli
        assert rec.events == [], entry['name']
        rise = g[-1] - g[0]
        assert np.max(np.abs(np.diff(g))) <= 0.02 * rise, entry['name']
        p = entry['params']
        pause = p['start_hold_s'] + p['approach_s'] + p['turn1_s'] + 0.5 * p['pause_s']
        single = g[np.searchsorted(rec.t_s, pause)]
        singles.append(single)
        doubles.append(g[-1])
        assert 1.0 < g[0] < 1.25                           # hooked
        assert single - g[0] == pytest.approx(0.975, abs=0.06)
        assert g[-1] - single == pytest.approx(0.975, abs=0.06)
    # two distinct winding levels, the same in every demonstration
    assert np.ptp(singles) < 0.1 and np.ptp(doubles) < 0.1
    assert min(doubles) - max(singles) > 0.8


def test_common_start_and_hand_distances_spread(recorded):
    """All start at the same pose (0.29 m) and wind at hand distances stratified over the
    range (nothing here asks that they sit near the grid's H_ref values)."""
    starts = np.array([recorded[n].hand_distance_m[0] for n in NAMES])
    assert np.ptp(starts) < 0.01 and abs(starts.mean() - 0.29) < 0.01
    winding = np.array([np.median(recorded[n].hand_distance_m[-300:]) for n in NAMES])
    assert np.all(np.diff(winding) > 0.015)                 # stratified, in order


def test_regenerated_from_its_seed_bit_for_bit(tmp_path):
    """The real path again (teacher -> source bag -> mock_baxter -> DDS -> recorder) for the
    first demonstration: the same bytes as the shipped bag."""
    from klwind_ros import demos
    entry = MANIFEST['demos'][0]
    # in this worker's own ROS domain (conftest), not the CLI's default private one
    code = demos.main(['--out', str(tmp_path), '--count', '10', '--only', '0',
                       '--seed', str(entry['seed']), '--domain-id', os.environ['ROS_DOMAIN_ID']])
    assert code == 0
    mcap = tmp_path / 'demo_00' / 'demo_00.mcap'
    assert hashlib.sha256(mcap.read_bytes()).hexdigest() == entry['mcap_sha256']
    assert ((tmp_path / 'demo_00' / 'metadata.yaml').read_bytes()
            == (BAGS / 'demo_00' / 'metadata.yaml').read_bytes())
