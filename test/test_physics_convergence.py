"""A physics winding counts only if a finer band does not undo it (issue 29, deliver 1).

The manoeuvre of config/plunge.yaml, nominal, at the world's resolution (48 nodes at 1 ms) and
at two finer ones (80 and 96 nodes at 0.5 ms): the full table is
``bench/physics_convergence.py`` (docs/physics_world.md)."""
import numpy as np
import pytest

pytest.importorskip('mujoco', reason='the physics world needs mujoco (tools/requirements.txt)')

from klwind_ros.core.band.physics import edge_strain  # noqa: E402
from klwind_ros.core.band.scene import load_scene  # noqa: E402
from klwind_ros.core.robot.kinematics import BaxterKinematics  # noqa: E402
from klwind_ros.teach.convergence import (  # noqa: E402
    COUNT_TOLERANCE,
    Resolution,
    measured_levels,
    run_manoeuvre,
    strict_count,
)
from klwind_ros.teach.plunge import load_winding  # noqa: E402
from klwind_ros.teach.plunge_teacher import home_pose  # noqa: E402
from klwind_ros.files import load_poses  # noqa: E402
from klwind_ros.files import config_path

KIN = BaxterKinematics()
GEOM = load_scene(config_path('scene.yaml'))
POSES = load_poses()
LEFT = np.array(POSES['left_hold'])
PHYSICS, WINDING = load_winding(config_path('plunge.yaml'), config_path('scene.yaml'))
HOME = home_pose(KIN, LEFT, np.array(POSES['start_right']))
#: the world's resolution and two finer ones
RESOLUTIONS = [Resolution.parse(r) for r in ('48@1', '80@0.5', '96@0.5')]


def test_a_count_holds_only_near_its_level():
    """A strand draped over the head (0.85 -> 2.43, levels 0.85 / 1.80 / 2.76) is no count at
    all, where the planner's nearest-level rule says two; a rise within the tolerance of a
    level's is that count."""
    levels = [0.85, 1.80, 2.76]
    assert strict_count(0.85, 2.43, levels) is None
    assert strict_count(0.85, 2.80, levels) == 2
    assert strict_count(0.92, 1.84, levels) == 1
    assert strict_count(0.85, 0.85 + 0.95 + COUNT_TOLERANCE + 0.01, levels) is None
    assert strict_count(0.85, 0.86, levels) == 0


def test_edge_strain_of_a_stretched_ring():
    """A regular 40-gon of twice the rest loop's perimeter: every edge at strain 1."""
    n, rest = 40, 0.4
    radius = 2 * rest / (2 * n * np.sin(np.pi / n))
    phi = 2 * np.pi * np.arange(n) / n
    ring = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.zeros(n)])
    assert np.allclose(edge_strain(ring, rest), 1.0)
    assert edge_strain(np.stack([ring, ring]), rest).shape == (2, n)


def test_resolution_text_is_nodes_at_milliseconds():
    r = Resolution.parse('80@0.5')
    assert (r.nodes, r.timestep_s, r.label) == (80, 0.0005, '80 @ 0.5 ms')
    with pytest.raises(ValueError, match='NODES@TIMESTEP_MS'):
        Resolution.parse('80')


def test_one_winding_holds_at_the_worlds_resolution_and_two_finer_ones():
    """Judged on the band itself: at each resolution the manoeuvre's GLI rises by one
    winding's (the rise of a band started wound once, measured in the same world at the same
    resolution), the run passes the physics teacher's screening (no event but slip), and
    the three end GLIs agree to within 0.05; the largest edge strain is finite and reported."""
    ends = []
    for res in RESOLUTIONS:
        levels = measured_levels(GEOM, res.apply(PHYSICS), LEFT, HOME, KIN)
        r = run_manoeuvre(1, 0.30, res, GEOM, PHYSICS, WINDING, LEFT, HOME, levels, KIN)
        assert r.count == 1, (res.label, r.gli_start, r.gli_end)
        assert r.problems == [] and set(r.events) <= {'slip'}, (res.label, r.problems)
        assert np.isfinite(r.max_strain) and r.max_strain > 0
        ends.append(r.gli_end)
    assert max(ends) - min(ends) < 0.05, ends
