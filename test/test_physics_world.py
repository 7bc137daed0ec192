"""The physics world (MuJoCo band): it holds what it should, fails where physics fails, and
tells the truth about it (issue 14)."""
import dataclasses
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip('mujoco', reason='the physics world needs mujoco (tools/requirements.txt)')

from klwind_ros.core.band.physics import (  # noqa: E402
    PhysicsDiverged,
    PhysicsSettings,
    PhysicsWorld,
    load_physics,
)
from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.band.world import advance, make_world  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.teach.moves import hand_distance_path, tip_at_tool_path  # noqa: E402
from klwind_ros.files import load_poses  # noqa: E402
from klwind_ros.files import config_path

from conftest import REPO, run_node  # noqa: E402

KIN = BaxterKinematics()
GEOM = load_scene(config_path('scene.yaml'))
POSES = load_poses()
LEFT = np.array(POSES['left_hold'])
SEED = np.array(POSES['start_right'])
SCHEDULE = (0.30, 0.20, 0.45, 0.30)


def run(world, times, path):
    states = [advance(world, KIN, q, LEFT, t) for t, q in zip(times, path)]
    return states


@pytest.fixture(scope='module')
def schedule_path():
    return hand_distance_path(KIN, SCHEDULE, LEFT, SEED)


@pytest.mark.parametrize('start,level', [('hooked', 0.9), ('wound1', 1.85), ('wound2', 2.8)])
def test_holds_through_hand_distance_changes(schedule_path, start, level):
    """0.30 -> 0.20 -> 0.45 -> 0.30 m: the GLI stays within 0.1 of its start, no event, and
    the tension rises with the hand distance."""
    states = run(make_world('physics', GEOM, start=start), *schedule_path)
    gli = np.array([s.gli for s in states])
    assert abs(gli[0] - level) < 0.1                   # the start it was asked for
    assert np.abs(gli - gli[0]).max() < 0.1
    assert [e for s in states for e in s.events] == []
    hand = np.array([s.hand_distance_m for s in states])
    tension = np.array([s.tension_n for s in states])
    at = {h: np.median(tension[np.abs(hand - h) < 0.005]) for h in (0.20, 0.30, 0.45)}
    assert 0 < at[0.20] < at[0.30] < at[0.45]
    assert states[-1].band.shape == (PhysicsSettings().nodes, 3)


def test_the_tip_pointed_at_the_tool_lets_the_band_fall_off():
    states = run(make_world('physics', GEOM), *tip_at_tool_path(KIN, LEFT, SEED))
    events = [e for s in states for e in s.events]
    assert 'off_rod' in events
    assert abs(states[-1].gli) < 0.05 and abs(states[0].gli) > 0.8


def test_hands_closer_than_the_rest_length_make_the_band_slack():
    times, path = hand_distance_path(KIN, (0.30, 0.10), LEFT, SEED, hold_s=1.0)
    states = run(make_world('physics', GEOM), times, path)
    first_slack = next(i for i, s in enumerate(states) if 'slack' in s.events)
    assert states[first_slack].hand_distance_m < GEOM.rest_length_m + 0.01
    assert states[-1].tension_n < PhysicsSettings().slack_tension_n


def test_deterministic():
    times, path = hand_distance_path(KIN, (0.30, 0.40), LEFT, SEED, seconds_per_leg=1.0,
                                     hold_s=0.2)
    a = run(make_world('physics', GEOM, start='wound1'), times, path)
    b = run(make_world('physics', GEOM, start='wound1'), times, path)
    assert all(np.array_equal(x.band, y.band) for x, y in zip(a, b))
    assert [x.gli for x in a] == [y.gli for y in b]


def test_contact_polygon_has_the_papers_seven_vertices(schedule_path):
    world = make_world('physics', GEOM)
    world.report_contact_polygon = True            # off by default: no consumer at run time
    state = run(world, schedule_path[0][:50], schedule_path[1][:50])[-1]
    assert state.contact_polygon.shape == (7, 3)
    assert abs(state.contact_gli - state.gli) < 0.15      # hooked: the polygon says as much


def test_a_simulation_that_diverges_stops_with_a_message():
    times, path = hand_distance_path(KIN, (0.30, 0.45), LEFT, SEED, seconds_per_leg=0.3,
                                     hold_s=0.1)
    world = PhysicsWorld(GEOM, PhysicsSettings(band_mass_kg=1e-5, band_ea_n=100.0,
                                               timestep_s=0.004))
    with pytest.raises(PhysicsDiverged, match='diverged at t = .* try a smaller timestep_s'):
        run(world, times, path)


def test_a_divergence_names_the_time_it_happened():
    """A world that runs well for 0.19 s and then diverges (its band made 1000 times
    stiffer): the time named lies in the update that failed, not MuJoCo's clock after the
    reset it does on a divergence (which said t = 0.001 s)."""
    times, path = hand_distance_path(KIN, (0.30, 0.45), LEFT, SEED, seconds_per_leg=0.3,
                                     hold_s=0.1)
    world = PhysicsWorld(GEOM, PhysicsSettings())
    run(world, times[:20], path[:20])
    world.model.flex_edgestiffness[:] *= 1000
    with pytest.raises(PhysicsDiverged) as caught:
        run(world, times[20:], path[20:])
    named = float(str(caught.value).split('t = ')[1].split(' s')[0])
    done = world.t_s - times[0]                    # the last update that did not fail
    assert done > 0.15
    assert done < named <= done + (times[1] - times[0]) + 1e-9, (named, done)


@pytest.mark.parametrize('line,setting', [
    ('band_mass_kg: 0', 'band_mass_kg'), ('band_ea_n: -1', 'band_ea_n'),
    ('timestep_s: 0.05', 'timestep_s'), ('nodes: 3', 'nodes'),
    ('object_shape: sphere', 'object_shape'), ('stiffness: 3', 'unknown physics settings'),
    ('fork_width_m: -0.02', 'fork_width_m'), ('soft_slats: 3', 'soft_slats'),
    ('soft_span_m: [0.08, 0.02]', 'soft_span_m'), ('soft_crush_m: 0', 'soft_crush_m'),
])
def test_bad_settings_name_the_setting(tmp_path, line, setting):
    scene = tmp_path / 'scene.yaml'
    scene.write_text((REPO / 'config' / 'scene.yaml').read_text() + f'  {line}\n')
    with pytest.raises(ValueError, match=setting):
        load_physics(scene)
    result = run_node('mock_baxter', {'world': 'physics', 'scene_file': str(scene)}, tmp_path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and setting in lines[0], result.stderr


def soft_hold(hand_m: float, nodes: int, timestep_s: float, start: str = 'wound2',
              slats: int = 8) -> list:
    """The rod world with a soft section (issue 36), the band started ``start``, from 0.30 m to
    ``hand_m`` over 2 s, then held 3 s."""
    physics = dataclasses.replace(load_physics(config_path('scene.yaml')), soft_slats=slats,
                                  nodes=nodes, timestep_s=timestep_s)
    times, path = hand_distance_path(KIN, (0.30, hand_m), LEFT, SEED, hold_s=3.0)
    return run(make_world('physics', GEOM, physics, start=start), times, path)


@pytest.mark.parametrize('nodes,timestep_s', [(80, 0.0005), (96, 0.0005)])
def test_a_soft_object_is_pressed_in_by_the_bands_tension(nodes, timestep_s):
    """Issue 36: the band wound twice and held at 0.20 and at 0.45 m presses the soft
    section's slats in the more, the tighter it is: its compression rises with the tension,
    and the stiffness chosen from the tension's arithmetic (docs/physics_world.md, "A soft
    object") crushes it at 0.45 m and not at 0.20 m. At the converged resolutions (at 48
    nodes the starting band's settling crosses the limit too: the doc says so)."""
    held = {h: soft_hold(h, nodes, timestep_s) for h in (0.20, 0.45)}
    tension = {h: np.median([s.tension_n for s in st[-100:]]) for h, st in held.items()}
    pressed = {h: np.median([s.object_compression_m for s in st[-100:]])
               for h, st in held.items()}
    events = {h: [e for s in st for e in s.events] for h, st in held.items()}
    assert tension[0.45] > 2 * tension[0.20] > 0
    assert pressed[0.45] > 1.4 * pressed[0.20] > 0.0008, pressed
    limit = PhysicsSettings().soft_crush_m
    assert max(s.object_compression_m for s in held[0.20]) < limit < pressed[0.45]
    assert events[0.20] == [] and events[0.45] == ['crushed'], events
    for st in held.values():                        # still wound twice
        assert abs(st[-1].gli - 2.8) < 0.1


def test_a_rigid_object_reports_no_compression_and_a_square_one_cannot_be_soft():
    rigid = soft_hold(0.30, 48, 0.001, slats=0)
    assert {s.object_compression_m for s in rigid} == {None}
    physics = dataclasses.replace(load_physics(config_path('scene.yaml')), soft_slats=8,
                                  object_shape='stick')
    with pytest.raises(ValueError, match='a soft section needs a round shaft'):
        run(make_world('physics', GEOM, physics), *hand_distance_path(
            KIN, (0.30, 0.31), LEFT, SEED, seconds_per_leg=0.1, hold_s=0.0))


def test_simulate_runs_in_the_physics_world(small_model):
    """The kinematic demonstrations' model against the physics band: whatever it does, the
    command reports it (the cross-world row of the physics main job, docs/results.md)."""
    out = subprocess.run([sys.executable, '-m', 'klwind_ros.simulate', '--model',
                          str(small_model), '--windings', '1', '--H-ref', '0.30', '--seconds',
                          '2', '--world', 'physics', '--json'], capture_output=True, text=True,
                         timeout=300, cwd=REPO)
    assert out.returncode == 0, out.stderr
    import json
    result = json.loads(out.stdout)
    assert result['world'] == 'physics' and result['tension_final_n'] is not None


def test_a_picture_of_the_scene():
    """The snapshot shows the blue band (MuJoCo offscreen where OpenGL is, else matplotlib)."""
    from klwind_ros.job.snapshot import snapshot_image
    world = make_world('physics', GEOM, start='wound1')
    times, path = hand_distance_path(KIN, (0.30,), LEFT, SEED, hold_s=0.1)
    state = run(world, times, path)[-1]
    image = snapshot_image(world, state)
    assert image.ndim == 3 and image.shape[2] == 3
    blue = (image[..., 2] > 150) & (image[..., 0] < 100)
    assert blue.sum() > 50


def test_driving_the_hands_together_raises_a_collision():
    """The right hand brought down toward the tool: at about 0.19 m its gripper base meets
    the left wrist's collision geometry, and the event says so; nothing before."""
    times, path = hand_distance_path(KIN, (0.30, 0.06), LEFT, SEED, hold_s=0.5)
    world = make_world('physics', GEOM)
    for t, q in zip(times, path):
        state = advance(world, KIN, q, LEFT, t)
        if 'collision' in state.events:
            break
    else:
        pytest.fail('no collision on the way down to 0.06 m')
    assert 0.12 < state.hand_distance_m < 0.22
    assert world._arms_overlap()


@pytest.mark.parametrize('shape', ['rod', 'stick', 'headed', 'collared', 'bladed'])
def test_object_shapes_hold_a_hooked_band(shape, schedule_path):
    world = PhysicsWorld(GEOM, PhysicsSettings(object_shape=shape))
    times, path = schedule_path
    states = run(world, times[:150], path[:150])
    assert abs(states[-1].gli) > 0.7 and not [e for s in states for e in s.events]
    names = {world.model.geom(i).name for i in range(world.model.ngeom)}
    assert ('object_head' in names) == (shape in ('headed', 'collared', 'bladed'))
    assert ('object_collar' in names) == (shape in ('collared', 'bladed'))
    assert ('object_blade' in names) == (shape == 'bladed')


def test_a_fork_spreads_the_band_over_both_its_pegs(schedule_path):
    """fork_width_m 0.08: the band rests on both pegs (contacts on each) and runs between
    them across the band line, 8 cm wide at the tool, and holds hooked like the peg."""
    import mujoco
    world = PhysicsWorld(GEOM, PhysicsSettings(object_shape='collared', fork_width_m=0.08))
    times, path = schedule_path
    states = run(world, times[:150], path[:150])
    assert abs(states[-1].gli) > 0.7 and not [e for s in states for e in s.events]
    m, d = world.model, world.data
    pegs = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f'tool_peg{k}') for k in (0, 1)]
    touched = {int(g) for c in range(d.ncon) for g in d.contact.geom[c] if g in pegs}
    assert touched == set(pegs)
    centres = np.array([d.geom_xpos[g] for g in pegs])
    assert abs(np.linalg.norm(centres[0] - centres[1]) - 0.08) < 1e-3
    band = states[-1].band
    low = band[band[:, 2] < band[:, 2].min() + 0.03]      # the band's part at the tool
    assert np.ptp(low @ (centres[0] - centres[1]) / 0.08) > 0.07


def test_a_crosswise_object_is_one_object_in_both_worlds():
    """rod_direction [1, 0, 0]: the rod runs along the gripper's x axis in the scene, in the
    kinematic world's band and in the MuJoCo object, not along the approach axis."""
    import dataclasses

    import mujoco

    from klwind_ros.core.band.scene import rod_axis
    geom = dataclasses.replace(GEOM, rod_direction=(1.0, 0.0, 0.0))
    q = POSES['start_right']
    right, left = KIN.gripper_poses(q, LEFT)
    base, u = rod_axis(right, geom)
    assert np.allclose(u, right[:3, 0]) and not np.allclose(u, right[:3, 2])
    world = PhysicsWorld(geom, PhysicsSettings(object_shape='collared'))
    state = advance(world, KIN, q, LEFT, 0.0)
    assert np.allclose(state.rod[-1] - state.rod[0], geom.rod_length_m * u)
    rod = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, 'object_rod')
    axis = world.data.geom_xmat[rod].reshape(3, 3)[:, 2]
    assert abs(abs(float(axis @ u)) - 1.0) < 1e-6
    kinematic = make_world('kinematic', geom).update(right, left)
    on_rod = kinematic.band[3:-3] - base                   # the helix vertices
    axial = on_rod @ u
    assert axial.min() > -1e-9 and axial.max() <= geom.rod_length_m + 1e-9
    radial = np.linalg.norm(on_rod - axial[:, None] * u, axis=1)
    assert np.allclose(radial[:-2], geom.rod_radius_m, atol=1e-6)


@pytest.fixture(scope='module')
def plunge_setup():
    from klwind_ros.teach.moves import holding_pose
    from klwind_ros.teach.plunge import load_plunge, plunge_path
    physics, plunge = load_plunge(config_path('plunge.yaml'), config_path('scene.yaml'))
    q0 = holding_pose(KIN, 0.30, LEFT, SEED)
    times, path, worst = plunge_path(KIN, q0, LEFT, GEOM, physics.peg_offset_m,
                                     physics.peg_axis, plunge, home_q=q0)
    return physics, times, path, worst


def test_the_plunge_is_a_motion_the_right_arm_can_execute(plunge_setup):
    """Every pose reached by the IK, every joint within its URDF limits and speed limit."""
    _, times, path, worst = plunge_setup
    assert worst[0] < 1e-3 and worst[1] < 1e-3
    limits = KIN.arm_limits('right')
    assert np.all(limits.contains(path))
    speed = np.abs(np.diff(path, axis=0)) / np.diff(times)[:, None]
    assert np.all(speed <= limits.velocity)
    # it ends level again, at the holding pose's position, rolled about the object's axis
    start, end = (KIN.gripper_poses(q, LEFT)[0] for q in (path[0], path[-1]))
    assert np.linalg.norm(start[:3, 3] - end[:3, 3]) < 1e-3
    assert start[:3, 2] @ end[:3, 2] > 0.999 and abs(path[-1][6] - path[0][6]) > 1.0


def test_the_plunge_winds_the_physics_band_once_and_the_winding_holds(plunge_setup):
    """From hooked (GLI about 0.87) to wound once (about 1.8; the band started wound once
    measures 1.85), with no event but the band sliding down the object on the way (slip), then
    through 0.30 -> 0.20 -> 0.45 -> 0.30 m without losing it. The same motion on the
    single-peg tool does not wind: the fork is what makes it work, not the GLI measure."""
    physics, times, path, _ = plunge_setup
    world = PhysicsWorld(GEOM, physics)
    states = run(world, times, path)
    gli = np.array([s.gli for s in states])
    assert 0.75 < gli[0] < 1.0 and gli[-1] > 1.7
    assert {e for s in states for e in s.events} <= {'slip'}
    hold_t, hold_path = hand_distance_path(KIN, (0.30, 0.20, 0.45, 0.30), LEFT, path[-1])
    after = run(world, hold_t + times[-1] + 0.01, hold_path)
    assert min(s.gli for s in after) > 1.7 and not [e for s in after for e in s.events]
    import dataclasses
    peg = PhysicsWorld(GEOM, dataclasses.replace(physics, fork_width_m=0.0))
    assert abs(run(peg, times, path)[-1].gli) < 1.2


@pytest.mark.parametrize('text,words', [
    ('plunge:\n  push_m: 0.5\n', 'push_m'), ('plunge:\n  roll_s: 0\n', 'roll_s'),
    ('plunge:\n  speed: 3\n', 'speed'), ('physics:\n  fork_width_m: -1\n', 'fork_width_m'),
    ('plunge: [\n', 'cannot read'), ('valve:\n  spin_s: 0\n', 'spin_s'),
    ('valve:\n  turn: 3\n', 'turn'), ('second:\n  push_m: 0.5\n', 'push_m'),
])
def test_a_bad_plunge_file_is_named_with_what_is_wrong(tmp_path, text, words):
    from klwind_ros.teach.plunge import load_winding
    path = tmp_path / 'plunge.yaml'
    path.write_text(text)
    with pytest.raises(ValueError, match=words) as info:
        load_winding(path)          # the plunge's loader and the valve's and second's
    assert str(path) in str(info.value) and '\n' not in str(info.value)


def test_a_bad_rod_direction_is_named():
    import dataclasses
    with pytest.raises(ValueError, match='rod_direction'):
        dataclasses.replace(GEOM, rod_direction=(0.0, 0.0, 0.0))


def test_config_plunge_is_the_plunge_s_defaults():
    """config/plunge.yaml and the Plunge and Winding dataclasses say the same (one source to
    edit)."""
    from klwind_ros.teach.plunge import Plunge, Winding, load_plunge, load_winding
    assert load_plunge(config_path('plunge.yaml'))[1] == Plunge()
    assert load_winding(config_path('plunge.yaml'))[1] == Winding()


@pytest.fixture(scope='module')
def winding_setup():
    """The manoeuvre for two windings from home at the physics teacher's speeds (45% of the
    URDF's: at 95% the second plunge does not wind, docs/physics_world.md)."""
    from klwind_ros.teach.moves import holding_pose
    from klwind_ros.teach.plunge import load_winding, winding_path
    from klwind_ros.teach.plunge_teacher import PhysicsTeacherSetup
    physics, winding = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
    q0 = holding_pose(KIN, 0.30, LEFT, SEED)

    def path(w):
        return winding_path(KIN, q0, LEFT, GEOM, physics.peg_offset_m, physics.peg_axis, w,
                            turns=2, home_q=q0, speed_margin=PhysicsTeacherSetup().speed_margin)
    return physics, winding, path


def test_the_valve_and_a_second_plunge_wind_the_band_twice_and_it_holds(winding_setup):
    """Hooked (about 0.87) -> wound once (about 1.8, held for seconds through the valve) ->
    wound twice (about 2.8), no event but the band sliding down the object, then through
    0.30 -> 0.20 -> 0.45 -> 0.30 m without losing it. Executable: every joint within its URDF
    limits and speeds, every pose reached but on the second plunge's way up, where the wrist
    roll is at its stop (by design) and the hand within 3 mm."""
    from klwind_ros.teach.plunge import WRIST_STOP_RAD
    physics, winding, path = winding_setup
    times, q, worst, at_stop = path(winding)
    limits = KIN.arm_limits('right')
    assert np.all(limits.contains(q))
    assert np.all(np.abs(np.diff(q, axis=0)) / np.diff(times)[:, None] <= limits.velocity)
    assert worst[0] < 1e-3 and worst[1] < 1e-3 and at_stop[0] < 3e-3
    assert q[:, 6].max() > limits.upper[6] - WRIST_STOP_RAD
    world = PhysicsWorld(GEOM, physics)
    states = run(world, times, q)
    gli = np.array([s.gli for s in states])
    assert 0.75 < gli[0] < 1.0 and gli[-1] > 2.7
    once = (gli > 1.7) & (gli < 1.95)
    assert once.sum() * np.median(np.diff(times)) > 3.0       # a plateau at one winding first
    assert {e for s in states for e in s.events} <= {'slip'}
    hold_t, hold_path = hand_distance_path(KIN, (0.30, 0.20, 0.45, 0.30), LEFT, q[-1])
    after = run(world, hold_t + times[-1] + 0.01, hold_path)
    assert min(s.gli for s in after) > 2.7 and not [e for s in after for e in s.events]


def test_without_the_valve_the_second_plunge_does_not_wind_again(winding_setup):
    """The valve is what makes the second winding: with it spinning 0 deg the second plunge
    finds its wrap beyond the blade and leaves at most a strand draped over the head."""
    import dataclasses

    from klwind_ros.teach.plunge import Valve
    physics, winding, path = winding_setup
    times, q, _, _ = path(dataclasses.replace(winding, valve=Valve(spin_deg=0.0)))
    assert run(PhysicsWorld(GEOM, physics), times, q)[-1].gli < 2.55



def test_the_plunge_winds_from_a_start_off_its_home_pose():
    """A start 21 mm off the home pose (0.01 rad noise on each joint, a draw that did not wind
    when the plunge began where the arm was): going home first, it winds."""
    from klwind_ros.teach.moves import holding_pose
    from klwind_ros.teach.plunge import load_plunge, plunge_path
    physics, plunge = load_plunge(config_path('plunge.yaml'), config_path('scene.yaml'))
    home = holding_pose(KIN, 0.30, LEFT, SEED)
    start = home + np.random.default_rng(3).normal(0.0, 0.01, 7)
    off = KIN.gripper_poses(start, LEFT)[0][:3, 3] - KIN.gripper_poses(home, LEFT)[0][:3, 3]
    assert np.linalg.norm(off) > 0.015
    times, path, worst = plunge_path(KIN, start, LEFT, GEOM, physics.peg_offset_m,
                                     physics.peg_axis, plunge, home_q=home)
    assert worst[0] < 1e-3 and worst[1] < 1e-3
    states = run(PhysicsWorld(GEOM, physics), times, path)
    assert states[-1].gli > 1.7 and {e for s in states for e in s.events} <= {'slip'}


class ReferenceWorld(PhysicsWorld):
    """The physics world as it was before its interface was made faster (issue 30): targets
    interpolated step by step, every right/left geometry pair asked of MuJoCo, the contact
    scan by set membership and made again for the state reported, the tension by np.median.
    Kept here only to check the fast path against."""

    def update(self, right_pose, left_pose, t_s, links=None):
        import mujoco
        links = links or {}
        if self.model is None:
            self._build(right_pose, left_pose, links)
            self.t_s = float(t_s)
            return self._state(right_pose, left_pose)
        m, d = self.model, self.data
        steps = int(round(min(max(float(t_s) - self.t_s, 0.0), 0.1) / m.opt.timestep))
        goal = self._poses(right_pose, left_pose, links)
        ids = self._target_ids
        (p0, q0), (p1, q1) = self._targets, goal
        q1 = np.where((np.sum(q0 * q1, axis=1) < 0)[:, None], -q1, q1)
        t0 = d.time
        for j in range(steps):
            a = (j + 1) / steps
            q = q0 + a * (q1 - q0)
            d.mocap_pos[ids] = p0 + a * (p1 - p0)
            d.mocap_quat[ids] = q / np.linalg.norm(q, axis=1, keepdims=True)
            mujoco.mj_step(m, d)
            if j % 5 == 4 or j == steps - 1:
                self._check_finite(t0 + (j + 1) * m.opt.timestep)
                on_object, on_tool = self._contacts()
                if len(on_object):
                    self._last_contact['object'] = d.time
                if len(on_tool):
                    self._last_contact['tool'] = d.time
        self._targets = goal
        self.t_s = max(self.t_s, float(t_s))
        return self._state(right_pose, left_pose)

    def _contacts(self):
        c = self.data.contact
        if not len(c.geom):
            return np.zeros(0, int), np.zeros(0, int)
        flex, geom, elem = np.asarray(c.flex), np.asarray(c.geom), np.asarray(c.elem)
        first = flex[:, 0] >= 0
        band = first | (flex[:, 1] >= 0)
        other = np.where(first, geom[:, 1], geom[:, 0])
        which = np.where(first, elem[:, 0], elem[:, 1])
        return (which[band & np.isin(other, list(self._object_geoms))],
                which[band & np.isin(other, list(self._tool_geoms))])

    def tension_n(self):
        m, d = self.model, self.data
        stretch = d.flexedge_length - m.flexedge_length0
        return float(np.median(np.maximum(stretch, 0.0)) * m.flex_edgestiffness[0])

    def _arms_overlap(self):
        import mujoco
        for a in self._side_geoms['right']:
            for b in self._side_geoms['left'] + sorted(self._tool_geoms):
                if mujoco.mj_geomDistance(self.model, self.data, a, b, 0.01, None) < 0:
                    return True
        return False


@pytest.mark.parametrize('start', ['hooked', 'wound2'])
def test_the_fast_world_gives_the_reference_series(schedule_path, start):
    """On the holding check (the plunge's bladed object and fork, whose arms come closest)
    and on a push of the right arm into the left gripper's reach: the same GLI and tension
    at every update, to the bit, and the same events at the same times."""
    physics = load_physics(config_path('scene.yaml'), config_path('plunge.yaml'))
    times, path = schedule_path
    # the push: the right hand 25 cm toward the left one over 0.5 s and back
    poke_t, poke = hand_distance_path(KIN, (0.30, 0.05, 0.30), LEFT, SEED, seconds_per_leg=0.5,
                                      hold_s=0.2)
    times = np.concatenate([times, times[-1] + 0.01 + poke_t])
    path = np.vstack([path, poke])
    fast, ref = PhysicsWorld(GEOM, physics, start), ReferenceWorld(GEOM, physics, start)
    a, b = run(fast, times, path), run(ref, times, path)
    assert [s.gli for s in a] == [s.gli for s in b]
    assert [s.tension_n for s in a] == [s.tension_n for s in b]
    assert fast.events_seen == ref.events_seen
    assert {e for _, e in ref.events_seen} & {'collision', 'slack'}   # the checks were met
