"""Scene geometry and the winding world (core): GLI levels, continuity, winding count, events."""
import numpy as np
import pytest

from klwind_ros.core.band.gli import gli
from klwind_ros.core.band.scene import (
    SceneGeometry,
    band_polygon,
    compatibility_events,
    hand_distance,
    load_scene,
    rod_polyline,
    strand_cuts_rod,
)
from klwind_ros.core.band.winding import WindingWorld
from klwind_ros.core.robot.ik import ArmIK
from klwind_ros.core.robot.kinematics import BaxterKinematics
from klwind_ros.files import config_path

GEOM = SceneGeometry()


def frame(z, origin, up=(0.0, 0.0, 1.0)):
    z = np.asarray(z, float) / np.linalg.norm(z)
    if abs(np.dot(z, up)) > 0.99:
        up = (1.0, 0.0, 0.0)
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.c_[x, np.cross(z, x), z]
    pose[:3, 3] = origin
    return pose


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def stir_poses(psi, band_line=(0, 1, 0), alpha_deg=30.0, distance=0.3, roll=0.0):
    """Right gripper at a fixed point, its axis tilted by ``alpha`` from the band line toward
    azimuth ``psi``, the way a wrist gimbals (the smallest rotation from the band line, so no
    net roll about the rod), then rolled by ``roll`` about its own axis; the tool
    ``distance`` along the band line."""
    line = np.asarray(band_line, float) / np.linalg.norm(band_line)
    base = frame(line, [0.7, -0.2, 0.1])
    e1, e2 = base[:3, 0], base[:3, 1]
    tilt_axis = np.cos(psi) * e2 - np.sin(psi) * e1         # line x (cos psi e1 + sin psi e2)
    right = base.copy()
    right[:3, :3] = rotation(tilt_axis, np.radians(alpha_deg)) @ base[:3, :3]
    right[:3, :3] = rotation(right[:3, 2], roll) @ right[:3, :3]
    left = frame(-line, base[:3, 3] + distance * line)
    return right, left


def test_config_file_is_the_default_geometry():
    assert load_scene(config_path('scene.yaml')) == GEOM


def test_gli_levels_and_linear_growth_in_phi():
    right, left = stir_poses(0.4)
    rod = rod_polyline(right, GEOM)
    phis = np.linspace(0, 2.5, 251)
    g = np.array([gli(band_polygon(right, left, p, GEOM), rod, closed_a=True) for p in phis])
    assert 1.0 < g[0] < 1.2                        # hooked: the rod through the band
    per_turn = np.polyfit(phis, g, 1)[0]
    assert 0.95 < per_turn < 1.0
    assert np.all(np.diff(g) > 0)
    assert np.max(np.abs(np.diff(g))) < 0.02       # no jump for 0.01 turn


def test_band_polygon_shape_and_contact():
    right, left = stir_poses(1.0)
    band = band_polygon(right, left, 1.3, GEOM)
    assert band.ndim == 2 and band.shape[1] == 3 and np.all(np.isfinite(band))
    base, u = right[:3, 3], right[:3, 2]
    rel = band - base
    axial = rel @ u
    radial = np.linalg.norm(rel - axial[:, None] * u, axis=1)
    on_rod = (axial > 0) & (axial < GEOM.rod_length_m)
    np.testing.assert_allclose(radial[on_rod], GEOM.rod_radius_m, atol=1e-12)
    # helix turns: hook + phi, sampled every helix_step_deg
    expected = int(np.ceil((GEOM.hook_turns + 1.3) * 360 / GEOM.helix_step_deg)) + 1
    assert abs(on_rod.sum() - expected) <= 2
    assert not strand_cuts_rod(band, right, GEOM)
    assert compatibility_events(band, right, left, GEOM) == []


@pytest.mark.parametrize('band_line,alpha', [((0, 1, 0), 30.0), ((0.3, 0.5, -0.8), 50.0),
                                             ((0, 0, -1), 20.0)])
def test_one_stirring_cycle_winds_one_turn(band_line, alpha):
    world = WindingWorld(GEOM)
    for psi in np.linspace(0, 2 * np.pi, 181):
        state = world.update(*stir_poses(psi, band_line, alpha))
    assert state.winding_turns == pytest.approx(1.0, abs=1e-9)
    for psi in np.linspace(2 * np.pi, 5 * np.pi, 271):
        state = world.update(*stir_poses(psi, band_line, alpha))
    assert state.winding_turns == pytest.approx(2.5, abs=1e-9)


def test_stirring_back_unwinds_and_holding_does_not_wind():
    world = WindingWorld(GEOM)
    for psi in np.linspace(0, 3 * np.pi, 271):
        world.update(*stir_poses(psi))
    for _ in range(50):
        state = world.update(*stir_poses(3 * np.pi))
    assert state.winding_turns == pytest.approx(1.5, abs=1e-9)
    for psi in np.linspace(3 * np.pi, np.pi, 181):
        state = world.update(*stir_poses(psi))
    assert state.winding_turns == pytest.approx(0.5, abs=1e-9)
    for psi in np.linspace(np.pi, -np.pi, 181):       # below the hooked band: clipped
        state = world.update(*stir_poses(psi))
    assert state.winding_turns == 0.0


def test_rigid_rotation_about_the_band_line_does_not_wind_but_a_spinning_rod_does():
    """The band is laid down by its line turning about the rod, in the rod's own frame."""
    world = WindingWorld(GEOM)
    right0, left = stir_poses(0.0)
    line = world.band_line(right0, left)
    contact = right0[:3, 3] + GEOM.hook_position_m * right0[:3, 2]
    for angle in np.linspace(0, 2 * np.pi, 181):       # the whole rod about the band line
        right = right0.copy()
        rot = rotation(line, angle)
        right[:3, :3] = rot @ right0[:3, :3]
        right[:3, 3] = contact + rot @ (right0[:3, 3] - contact)
        state = world.update(right, left)
    assert state.winding_turns == pytest.approx(0.0, abs=1e-9)
    world = WindingWorld(GEOM)
    for roll in np.linspace(0, -2 * np.pi, 181):       # a spool: the rod on its own axis
        state = world.update(*stir_poses(0.0, roll=roll))
    assert state.winding_turns == pytest.approx(1.0, abs=1e-9)


def test_a_hand_orbiting_the_band_winds_too():
    """The contact circles a vertical line while the rod points down at a tool close by:
    the band line precesses widely, and one cycle is still one turn."""
    world = WindingWorld(GEOM)
    tool = frame([1.0, 0.0, 0.0], [0.6, -0.1, -0.05])
    down = frame([0.0, 0.0, -1.0], [0.0, 0.0, 0.0])
    for psi in np.linspace(0, -2 * np.pi, 361):     # clockwise seen from above: winding
        right = down.copy()          # tilted 23 degrees toward psi, no roll: a wrist
        right[:3, :3] = rotation([-np.sin(psi), np.cos(psi), 0.0], -0.4) @ down[:3, :3]
        right[:3, 3] = [0.6 + 0.16 * np.cos(psi), -0.1 + 0.16 * np.sin(psi), 0.05]
        state = world.update(right, tool)
    assert state.winding_turns == pytest.approx(1.0, abs=1e-9)


def test_gli_is_continuous_along_a_stirring_motion():
    world = WindingWorld(GEOM)
    g = [world.update(*stir_poses(psi)).gli for psi in np.linspace(0, 4 * np.pi, 721)]
    assert np.max(np.abs(np.diff(g))) < 0.02 * (g[-1] - g[0])
    assert g[-1] - g[0] == pytest.approx(2 * 0.975, abs=0.05)


def test_slack_and_contact_loss_events():
    right, left = stir_poses(0.0, distance=0.08)
    band = band_polygon(right, left, 0.0, GEOM)
    assert hand_distance(right, left) < GEOM.rest_length_m
    assert 'slack' in compatibility_events(band, right, left, GEOM)
    # a strand straight through the middle of the rod
    right, left = stir_poses(0.0)
    base, u = right[:3, 3], right[:3, 2]
    side = right[:3, 0]
    cutting = np.vstack([band_polygon(right, left, 0.0, GEOM),
                         base + 0.08 * u + 0.05 * side, base + 0.08 * u - 0.05 * side])
    assert strand_cuts_rod(cutting, right, GEOM)
    assert 'contact_loss' in compatibility_events(cutting, right, left, GEOM)


def test_scene_file_errors_name_the_file(tmp_path):
    bad = tmp_path / 'scene.yaml'
    bad.write_text('scene:\n  rod_lenght_m: 0.2\n')
    with pytest.raises(ValueError, match=r'scene.yaml: unknown scene keys \[.rod_lenght_m.\]'):
        load_scene(bad)
    bad.write_text('scene:\n  rod_radius_m: -1\n')
    with pytest.raises(ValueError, match='rod_radius_m must be > 0'):
        load_scene(bad)
    bad.write_text('scene:\n  helix_step_deg: 90\n')
    with pytest.raises(ValueError, match='helix_step_deg'):
        load_scene(bad)


def test_ik_reaches_position_and_direction_within_limits():
    kin = BaxterKinematics()
    limits = kin.arm_limits('right')
    rng = np.random.default_rng(4)
    for frame_name in ('right_gripper', 'right_w1'):
        ik = ArmIK(kin, 'right', [0, -0.55, 0, 0.75, 0, 1.26, 0], position_frame=frame_name)
        for _ in range(5):
            target_q = rng.uniform(limits.lower * 0.6, limits.upper * 0.6)
            p, u = ik.forward(target_q)
            r = ik.solve([0, -0.55, 0, 0.75, 0, 1.26, 0], p, u, iterations=200)
            assert r.position_error_m < 1e-4 and r.direction_error_rad < 1e-4
            assert limits.contains(r.q)


def test_the_contact_loss_prefilter_keeps_every_segment_the_sampling_finds():
    """strand_cuts_rod samples only the segments _may_come_within keeps: it must keep every
    segment whose dense sampling comes within the limit (else a cut strand would go
    unreported), and drop most of the rest (else it would not be a filter). Random segments
    around a rod: crossing it, grazing it, parallel to it at the limit, beyond its ends."""
    from klwind_ros.core.band.scene import _may_come_within, _segment_axis_distance
    rng = np.random.default_rng(3)
    base, u, length, limit = np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.16, 0.0075
    a = rng.uniform([-0.02, -0.02, -0.05], [0.02, 0.02, 0.21], size=(20000, 3))
    b = a + rng.normal(size=(20000, 3)) * rng.choice([0.003, 0.03, 0.1], size=(20000, 1))
    b[::5, :2] = a[::5, :2]                            # parallel to the axis
    a[1::7, 2], b[1::7, 2] = length + 1e-4, length + 0.02    # both beyond the free end
    found = _segment_axis_distance(a, b, base, u, length) < limit
    kept = _may_come_within(a, b, base, u, length, limit)
    assert found.sum() > 2000
    assert not np.any(found & ~kept)
    assert kept.sum() < 1.5 * found.sum()
