"""The physics world: a closed elastic band simulated with MuJoCo, on the Baxter's grippers.

The band is a closed 1-D flex ring (``flexcomp type="direct" dim="1"``) between a peg on the
left tool and the object held by the right gripper. Both are free bodies welded to mocap
targets that follow the gripper poses of the forward kinematics, so they collide with each
other and with the band. The forearms, wrists, hands and fingers of both arms are mocap
bodies with the URDF's collision primitives, so no motion passes the band or the object
through the robot. Gripper motion is interpolated between updates (positions linearly,
orientations by slerp) over sub-steps of ``timestep_s``.

The object (``object_shape``) is a rod, a box-section stick, a rod with a head on its free
end, a headed rod or stick with a collar, the collared rod with a blade (a thin plate) between
collar and head, or a spool (round collar and head); a round shaft may have a soft section
(``soft_slats``: rigid slats on radial springs, a paper tube the band can crush); it lies along
the scene's ``rod_direction`` in the right gripper frame. The tool is one peg, or with
``fork_width_m`` > 0 two pegs that spread the band (the world the plunge of
:mod:`klwind_ros.teach.plunge` winds; ``config/plunge.yaml``).

It follows :class:`~klwind_ros.core.band.world.BandWorld`; what it adds to the kinematic world's
outputs is what only physics knows: the band tension, and events detected from the simulation
itself (each reported once, when it begins):

- ``slack``: median edge tension below ``slack_tension_n``;
- ``contact_loss``: no band contact with the object, or with the tool, for ``contact_loss_s``;
- ``off_rod``: the band no longer encircles the object's axis (GLI magnitude below 0.5 with no
  contact on the object): it fell past the tip;
- ``slip``: the band's contact on the object moved more than ``slip_m`` along its axis;
- ``collision``: the object or the tool was pushed off its gripper (the weld error exceeds
  ``weld_error_m`` or ``weld_error_rad``), i.e. a motion drove one body into another, or the
  two arms' collision geometry overlaps.
- ``crushed`` (an object with a soft section, ``soft_slats`` > 0): the section's radial
  compression (its slats' mean inward travel, ``object_compression_m`` of every state)
  passed ``soft_crush_m``; it stays crushed. The slats stay elastic: the event is the
  tube's failure, its dent is not modelled.

It also measures the paper's 7-vertex contact polygon (Fig. 5: 3 vertices on the tool, 3 on the
object, 1 in the middle of the returning strand) from the simulated contacts, and its GLI.
Settings (``physics:`` in config/scene.yaml) and measured behaviour: docs/physics_world.md.
"""
from __future__ import annotations

import dataclasses
import enum
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from .gli import gli
from .scene import SceneGeometry, hand_distance, object_mount, rod_axis, rod_polyline
from .state import BandState
from ..yaml_map import read_mapping
from ..yaml_map import section as mapping_section

# offscreen rendering without a display: EGL, unless the user chose (read when mujoco loads)
os.environ.setdefault('MUJOCO_GL', 'egl')

#: the links of each arm that get collision geometry (their URDF collision primitives)
COLLISION_LINKS = ('lower_forearm', 'wrist', 'hand_link', 'gripper_base_link')
FINGER_LINKS = ('gripper_l_finger', 'gripper_r_finger', 'gripper_l_finger_tip',
                'gripper_r_finger_tip')
MAX_GAP_S = 0.1           # a longer gap between updates is simulated as this
MIN_TIMESTEP_S = 1e-4     # the shortest physics step accepted
MAX_NODE_STEPS_PER_S = 6e5   # band nodes / timestep_s accepted (128 nodes at 0.25 ms: 5.1e5)
OWNER_OBJECT, OWNER_TOOL = 1, 2     # geoms of the object and the tool, in the contact scan


class ObjectShape(str, enum.Enum):
    """The object held in the right hand."""

    ROD = 'rod'               # a capsule of the scene's radius and length
    STICK = 'stick'           # a box-section stick, 2 rod radii wide, like the paper's
    HEADED = 'headed'         # the rod with a box head on its free end
    COLLARED = 'collared'     # the headed rod with a collar (a thin box) between hook and head
    COLLARED_STICK = 'collared_stick'   # the same on a box-section stick
    BLADED = 'bladed'         # the collared rod with a blade between collar and head
    SPOOL = 'spool'           # the rod with round flanges: a disc collar and a disc head


#: each object shape's parts: the section of its shaft, its head and collar (None, 'box' or
#: 'disc') and its blade (None or 'box')
SHAPE_PARTS = {
    ObjectShape.ROD: ('round', None, None, None),
    ObjectShape.STICK: ('square', None, None, None),
    ObjectShape.HEADED: ('round', 'box', None, None),
    ObjectShape.COLLARED: ('round', 'box', 'box', None),
    ObjectShape.COLLARED_STICK: ('square', 'box', 'box', None),
    ObjectShape.BLADED: ('round', 'box', 'box', 'box'),
    ObjectShape.SPOOL: ('round', 'disc', 'disc', None),
}


class Start(str, enum.Enum):
    """How the band starts."""

    HOOKED = 'hooked'
    WOUND1 = 'wound1'
    WOUND2 = 'wound2'

    @property
    def turns(self) -> int:
        return {'hooked': 0, 'wound1': 1, 'wound2': 2}[self.value]


class PhysicsDiverged(RuntimeError):
    """The simulation produced NaN or an unstable acceleration; the message says when."""


@dataclass(frozen=True)
class PhysicsSettings:
    """What physics needs beyond the scene geometry (``physics:`` in config/scene.yaml).

    The band's rest length follows from the scene's ``rest_length_m`` (the hand distance
    below which the band is slack): a loop of twice that plus the wraps round peg and object.
    """

    nodes: int = 48                        # band vertices
    timestep_s: float = 0.001
    band_radius_m: float = 0.002
    band_mass_kg: float = 0.02
    band_ea_n: float = 1.75                # axial stiffness E * A, N (tension per unit strain)
    edge_damping: float = 0.05
    friction: float = 0.8
    peg_radius_m: float = 0.005
    peg_half_length_m: float = 0.015
    peg_offset_m: float = 0.03             # peg beyond the left fingertips, along their axis
    peg_axis: tuple = (0.857, 0.516, 0.0)  # in the left gripper frame (horizontal when held)
    flange_radius_m: float = 0.02
    flange_half_thickness_m: float = 0.002
    fork_width_m: float = 0.0              # > 0: two pegs this far apart that spread the band
    object_shape: str = ObjectShape.ROD.value
    head_size_m: tuple = (0.04, 0.06, 0.03)
    collar_size_m: tuple = (0.08, 0.08, 0.012)
    collar_position_m: float = 0.07        # collar centre from the rod base (collared only)
    # a plate across the rod (bladed only): a wrap slides past it toward the hand when its
    # long side points down the band, and is held by it when the object points at the tool
    blade_size_m: tuple = (0.06, 0.015, 0.012)
    blade_position_m: float = 0.10         # blade centre from the rod base
    body_mass_kg: float = 0.2              # object and tool, each
    slack_tension_n: float = 0.1
    contact_loss_s: float = 0.2
    slip_m: float = 0.02
    weld_error_m: float = 0.01
    weld_error_rad: float = 0.15
    wind_pitch_m: float = 0.008            # spacing of the turns of a wound start
    # a soft section (issue 36; soft_slats 0: the object is rigid): the round shaft from
    # soft_span_m[0] to soft_span_m[1] (from the rod base) is soft_slats rigid slats on radial
    # springs round a thinner core, as a paper tube that the band's pressure can crush
    soft_slats: int = 0
    soft_span_m: tuple = (0.015, 0.075)
    soft_slat_thickness_m: float = 0.003
    soft_travel_m: float = 0.004           # how far a slat can be pressed in (to the core)
    soft_stiffness_n_per_m: float = 3700.0  # each slat's radial spring
    soft_damping_n_s_per_m: float = 10.0   # about critical for the slat mass and spring
    soft_slat_mass_kg: float = 0.005
    soft_crush_m: float = 0.002            # mean compression past which it is ``crushed``

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == 'object_shape':
                if value not in [s.value for s in ObjectShape]:
                    raise ValueError(f'physics setting object_shape: {value!r} is not one of '
                                     f'{[s.value for s in ObjectShape]}')
            elif f.name in ('head_size_m', 'collar_size_m', 'blade_size_m'):
                size = _floats(value)
                if size is None or size.shape != (3,) or not np.all(size > 0):
                    raise ValueError(f'physics setting {f.name}: 3 sizes > 0, got {value}')
            elif f.name == 'peg_axis':
                axis = _floats(value)
                if axis is None or axis.shape != (3,) or not np.isfinite(axis).all() or \
                        np.linalg.norm(axis) < 1e-6:
                    raise ValueError(f'physics setting peg_axis: a 3-vector, got {value}')
            elif f.name == 'soft_slats':
                if not isinstance(value, int) or isinstance(value, bool) or \
                        not (value == 0 or 6 <= value <= 32):
                    raise ValueError(f'physics setting soft_slats: 0 (rigid) or an integer in '
                                     f'[6, 32], got {value!r}')
            elif f.name == 'soft_span_m':
                span = _floats(value)
                if span is None or span.shape != (2,) or not np.isfinite(span).all() or \
                        not 0 <= span[0] < span[1]:
                    raise ValueError(f'physics setting soft_span_m: two distances 0 <= from < '
                                     f'to (m from the rod base), got {value}')
            elif f.name == 'nodes':
                if not isinstance(value, int) or not 8 <= value <= 400:
                    raise ValueError(f'physics setting nodes: an integer in [8, 400], got '
                                     f'{value!r}')
            elif isinstance(value, bool) or not (isinstance(value, (int, float))
                                                 and math.isfinite(value) and value > 0):
                if f.name in ('peg_offset_m', 'fork_width_m') and \
                        isinstance(value, (int, float)) and value == 0:
                    continue
                raise ValueError(f'physics setting {f.name}: must be a finite number > 0, '
                                 f'got {value!r}')
        if self.timestep_s > 0.005:
            raise ValueError(f'physics setting timestep_s: {self.timestep_s} s is too long '
                             'for a stiff band (at most 0.005 s; 0.001 s is stable)')
        if self.timestep_s < MIN_TIMESTEP_S:
            # a 10 ms update is then thousands of steps in one callback, which no SIGINT
            # interrupts (1e-7 s hung mock_baxter)
            raise ValueError(f'physics setting timestep_s: {self.timestep_s} s is too short '
                             f'(at least {MIN_TIMESTEP_S} s; the finest studied is 0.00025 s)')
        if self.nodes / self.timestep_s > MAX_NODE_STEPS_PER_S:
            # the work of a simulated second: one update (at most MAX_GAP_S) must end within
            # about a second, since no SIGINT reaches the node while it runs
            raise ValueError(f'physics setting nodes, timestep_s: {self.nodes} nodes every '
                             f'{self.timestep_s} s is too fine (nodes / timestep_s at most '
                             f'{MAX_NODE_STEPS_PER_S:.0f} per s; 128 nodes at 0.00025 s is '
                             'the finest studied)')


@dataclass(frozen=True)
class Resolution:
    """A band resolution: ``nodes`` vertices simulated every ``timestep_s``."""

    nodes: int
    timestep_s: float

    @classmethod
    def parse(cls, text: str) -> 'Resolution':
        """``'80@0.5'``: 80 nodes at 0.5 ms."""
        nodes, sep, step_ms = str(text).partition('@')
        try:
            if not sep:
                raise ValueError
            return cls(int(nodes), float(step_ms) * 1e-3)
        except ValueError:
            raise ValueError(f'resolution {text!r}: expected NODES@TIMESTEP_MS, e.g. 80@0.5'
                             ) from None

    @classmethod
    def of(cls, physics: PhysicsSettings) -> 'Resolution':
        """The resolution ``physics`` runs at."""
        return cls(physics.nodes, physics.timestep_s)

    @property
    def label(self) -> str:
        return f'{self.nodes} @ {self.timestep_s * 1e3:g} ms'

    @property
    def text(self) -> str:
        """As :meth:`parse` reads it (mock_baxter's ``band_resolution``)."""
        return f'{self.nodes}@{self.timestep_s * 1e3:g}'

    def apply(self, physics: PhysicsSettings) -> PhysicsSettings:
        return dataclasses.replace(physics, nodes=self.nodes, timestep_s=self.timestep_s)


def _floats(value) -> np.ndarray | None:
    """``value`` as a float array, or None if it is not numbers (text, booleans)."""
    if isinstance(value, (str, bool)) or any(isinstance(v, (str, bool))
                                             for v in np.ravel(np.asarray(value, object))):
        return None
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None


_VECTOR_SETTINGS = ('head_size_m', 'collar_size_m', 'blade_size_m', 'peg_axis',
                    'soft_span_m')


def _settings_mapping(section: dict, source) -> dict:
    """``section`` with its names checked and its lists as tuples (YAML and JSON give lists;
    the settings are frozen); ValueError naming ``source`` for a name that is no setting."""
    known = {f.name for f in dataclasses.fields(PhysicsSettings)}
    unknown = sorted(set(section) - known)
    if unknown:
        raise ValueError(f'{source}: unknown physics settings {unknown}')
    section = dict(section)
    for key in _VECTOR_SETTINGS:
        if isinstance(section.get(key), list):           # else the check names the setting
            section[key] = tuple(section[key])
    return section


def physics_from_dict(data, source) -> PhysicsSettings:
    """Physics settings from a mapping (``dataclasses.asdict`` of them, as a demonstration
    set's manifest and a model file's header keep them); ValueError naming ``source``."""
    if not isinstance(data, dict):
        raise ValueError(f'{source}: physics settings must be a mapping, got '
                         f'{type(data).__name__}')
    try:
        return PhysicsSettings(**_settings_mapping(data, source))
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{source}: {exc}') from None


def _physics_section(path: str | Path) -> dict:
    path = Path(path)
    section = mapping_section(read_mapping(path, 'physics settings'), 'physics', path)
    return _settings_mapping(section, path)


def load_physics(path: str | Path | None, overrides: str | Path | None = None
                 ) -> PhysicsSettings:
    """The ``physics:`` section of a scene YAML (defaults where it has none, and for no
    ``path``), with the ``physics:`` section of ``overrides`` (for example config/plunge.yaml)
    on top; ValueError naming the file."""
    section = _physics_section(path) if path is not None else {}
    extra = _physics_section(overrides) if overrides is not None else {}
    try:
        return PhysicsSettings(**{**section, **extra})
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{overrides if extra else path}: {exc}') from None


@njit(cache=True, nogil=True)
def _band_contacts(flex, geom, elem, owner) -> tuple[np.ndarray, np.ndarray]:
    """The band elements in contacts with the object's and the tool's geoms, from MuJoCo's
    contact arrays (ncon, 2) ``flex``, ``geom``, ``elem`` and each geom's owner (ngeom,).
    Compiled: the scan runs twice an update, and as array expressions it cost more than
    MuJoCo's collision pass found the contacts in."""
    on_object = np.empty(flex.shape[0], np.int64)
    on_tool = np.empty(flex.shape[0], np.int64)
    n_object = n_tool = 0
    for c in range(flex.shape[0]):
        if flex[c, 0] >= 0:
            other, which = geom[c, 1], elem[c, 0]
        elif flex[c, 1] >= 0:
            other, which = geom[c, 0], elem[c, 1]
        else:
            continue
        # a flex-flex contact (self-collision) has no geom: -1, owned by nobody
        if other < 0:
            continue
        if owner[other] == OWNER_OBJECT:
            on_object[n_object] = which
            n_object += 1
        elif owner[other] == OWNER_TOOL:
            on_tool[n_tool] = which
            n_tool += 1
    return on_object[:n_object], on_tool[:n_tool]


def warm_up() -> None:
    """Compile (or load from numba's cache) the world's kernels (its contact scan and the
    GLI) on tiny inputs of the types MuJoCo gives, so that a node's first update does not
    pay for them."""
    from .gli import warm_up as gli_warm_up
    pairs = np.zeros((4, 2), np.int32)[::2]           # MuJoCo's arrays are strided views
    _band_contacts(pairs, pairs, pairs, np.zeros(1, np.int8))
    gli_warm_up()


# geometry ---------------------------------------------------------------------------------
def _quat(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    import mujoco
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=float).ravel())
    return q


def _xyz(v) -> str:
    return ' '.join(f'{float(x):.7g}' for x in v)


def urdf_collisions(urdf: Path, links: list[str]) -> dict[str, list[tuple]]:
    """Collision primitives of ``links``: per link a list of (type, size, origin (4, 4)) with
    type 'cylinder' (size radius, half-length) or 'box' (half sizes), in the link frame."""
    root = ET.parse(urdf).getroot()
    out = {name: [] for name in links}
    for link in root.findall('link'):
        name = link.get('name')
        if name not in out:
            continue
        for col in link.findall('collision'):
            origin = col.find('origin')
            xyz = np.array((origin.get('xyz', '0 0 0') if origin is not None else '0 0 0')
                           .split(), dtype=float)
            rpy = np.array((origin.get('rpy', '0 0 0') if origin is not None else '0 0 0')
                           .split(), dtype=float)
            pose = np.eye(4)
            pose[:3, :3] = _rpy(*rpy)
            pose[:3, 3] = xyz
            geom = col.find('geometry')[0]
            if geom.tag == 'cylinder':
                size = (float(geom.get('radius')), 0.5 * float(geom.get('length')))
            elif geom.tag == 'box':
                size = tuple(0.5 * np.array(geom.get('size').split(), dtype=float))
            else:
                continue
            out[name].append((geom.tag, size, pose))
    return out


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _resample_closed(points: np.ndarray, n: int) -> np.ndarray:
    """n points equally spaced along the closed polyline ``points``."""
    closed = np.vstack([points, points[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    target = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack([np.interp(target, s, closed[:, k]) for k in range(3)])


def tool_peg(left_pose: np.ndarray, peg_offset_m: float, peg_axis_local) -> tuple:
    """The tool's peg (or the fork's middle), (3,) m, and its axis (3,), base frame, for the
    left gripper pose (4, 4): ``peg_offset_m`` along the gripper's approach axis, the axis
    ``peg_axis_local`` in the gripper frame."""
    peg = left_pose[:3, 3] + left_pose[:3, :3] @ np.array([0.0, 0.0, peg_offset_m])
    return peg, left_pose[:3, :3] @ np.asarray(peg_axis_local, dtype=float)


def loop_around(rod_base: np.ndarray, u: np.ndarray, hook_s: float, peg: np.ndarray,
                peg_axis: np.ndarray, wrap_r: float, peg_wrap_r: float, turns: int,
                pitch: float, samples: int = 400, spread: np.ndarray | None = None
                ) -> np.ndarray:
    """A taut closed band around the object and the peg: it leaves the peg, wraps the object
    (half a turn and ``turns`` more, advancing ``pitch`` a turn toward the free end) and goes
    back round the peg. With ``spread`` (3,) m, the tool is two pegs at peg +- spread / 2 and
    the band goes round the outside of both. Points (samples, 3)."""
    contact = rod_base + hook_s * u
    to_peg = peg - contact
    e_t = to_peg - np.dot(to_peg, u) * u
    e_t /= np.linalg.norm(e_t)
    e_b = np.cross(u, e_t)
    theta = np.linspace(0.5 * np.pi, 1.5 * np.pi + 2 * np.pi * turns, 200 + 200 * turns)
    s = hook_s + pitch * (theta - theta[0]) / (2 * np.pi)
    wrap = (rod_base + s[:, None] * u + wrap_r * (np.cos(theta)[:, None] * e_t
                                                    + np.sin(theta)[:, None] * e_b))
    a = peg_axis / np.linalg.norm(peg_axis)
    away = peg - contact - np.dot(peg - contact, a) * a
    away /= np.linalg.norm(away)
    if spread is None:
        # round the peg: a half circle about its axis on the side away from the object
        side = np.cross(a, away)
        if np.dot(side, wrap[-1] - peg) < 0:
            side = -side
        phi = np.linspace(0.0, np.pi, 100)
        around = peg + peg_wrap_r * (np.cos(phi)[:, None] * side + np.sin(phi)[:, None] * away)
    else:
        # round the outside of the peg on wrap[-1]'s side, across, round the other one
        half = 0.5 * np.asarray(spread, dtype=float)
        out = half / np.linalg.norm(half)
        if np.dot(out, wrap[-1] - wrap[0]) < 0:
            out, half = -out, -half
        phi = np.linspace(0.0, 0.5 * np.pi, 50)
        first = peg + half + peg_wrap_r * (np.cos(phi)[:, None] * out
                                           + np.sin(phi)[:, None] * away)
        second = peg - half + peg_wrap_r * (np.sin(phi)[:, None] * -out
                                            + np.cos(phi)[:, None] * away)
        around = np.vstack([first, second])
    return _resample_closed(np.vstack([wrap, around]), samples)


def starting_band(geom: SceneGeometry, settings: PhysicsSettings, right_pose: np.ndarray,
                  left_pose: np.ndarray, turns: int, samples: int = 400
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The band the world starts with, wound ``turns`` times on the object at these gripper
    poses: its ``samples`` vertices (samples, 3) before resampling to the band's nodes, and the
    unit direction (3,) a fork spreads it along (across its line to the object, along the
    pegs' normal)."""
    s, g = settings, geom
    base, u = rod_axis(right_pose, g)
    peg, peg_axis = tool_peg(left_pose, s.peg_offset_m, s.peg_axis)
    across = np.cross(peg_axis, base + g.hook_position_m * u - peg)
    across /= np.linalg.norm(across)
    points = loop_around(base, u, g.hook_position_m, peg, peg_axis,
                         g.rod_radius_m + s.band_radius_m + 0.0007,
                         s.peg_radius_m + s.band_radius_m + 0.0007, turns, s.wind_pitch_m,
                         samples=samples,
                         spread=s.fork_width_m * across if s.fork_width_m else None)
    return points, across


def rest_loop_m(geom: SceneGeometry, settings: PhysicsSettings) -> float:
    """The band's rest length, m: slack once the hands are closer than the scene's
    ``rest_length_m`` (twice that, the fork's spread, and the half wraps round peg and
    object)."""
    return (2 * geom.rest_length_m + settings.fork_width_m
            + np.pi * (geom.rod_radius_m + settings.peg_radius_m + 2 * settings.band_radius_m))


def edge_strain(band: np.ndarray, rest_loop: float) -> np.ndarray:
    """Strain of each edge of closed bands (..., nodes, 3): length over the rest edge length
    (``rest_loop`` / nodes), less 1; shape (..., nodes)."""
    band = np.asarray(band, dtype=float)
    edges = np.linalg.norm(np.roll(band, -1, axis=-2) - band, axis=-1)
    return edges / (rest_loop / band.shape[-2]) - 1.0


@dataclass(frozen=True)
class BandTug:
    """A pull on the band's outer turn, as a finger hooking it off over the object's free end
    (a band that partly unwinds; issue 16, deliver 4): from world time ``at_s`` for
    ``duration_s``, the band nodes within ``radius_m`` of the object's axis and more than
    ``beyond_m`` from its held end (chosen when the tug begins; the default is the collar's
    far face, where a plunge leaves its new turn) are pulled along the object's axis toward
    its free end with ``force_n`` in all, shared evenly. Measured on the plunge's winding
    (docs/findings.md, "A band pulled unwound"): 8 N over 0.5 s leaves it wound, 15 N pulls one turn off (GLI 1.80 ->
    0.89, the band still round the object), 25 N over 1 s pulls the band off the object."""

    at_s: float
    duration_s: float = 0.5
    force_n: float = 15.0
    beyond_m: float = 0.076
    radius_m: float = 0.03

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'band tug {f.name}: a finite number >= 0, got {value!r}')


# the world --------------------------------------------------------------------------------
class PhysicsWorld:
    """A MuJoCo band on the Baxter's grippers (see the module docstring).

    Parameters
    ----------
    geom : the scene geometry (object radius and length, hook position, rest length).
    settings : the physics settings.
    start : how the band starts: hooked, wound once or twice.
    urdf : the URDF whose collision primitives the arms get (default: the kinematics').
    tug : a pull on the band's outer turn (:class:`BandTug`), or None.
    contact_polygon : whether each state carries the paper's contact polygon and its GLI
        (:meth:`contact_polygon`; no consumer at run time needs it, and its GLI is a second
        one per update).
    """

    def __init__(self, geom: SceneGeometry, settings: PhysicsSettings = PhysicsSettings(),
                 start: Start | str = Start.HOOKED, urdf: Path | None = None,
                 tug: BandTug | None = None, contact_polygon: bool = False) -> None:
        self.geom, self.settings = geom, settings
        self.report_contact_polygon = contact_polygon
        self.tug = tug
        self._tug_nodes: np.ndarray | None = None
        self.start = Start(start) if isinstance(start, str) else start
        if urdf is None:
            from ..robot.kinematics import default_urdf_path
            urdf = default_urdf_path()
        self._links = {}
        for side, prefix, finger in (('right', 'right_', 'r_'), ('left', 'left_', 'l_')):
            names = [prefix + n for n in COLLISION_LINKS] + [finger + n for n in FINGER_LINKS]
            for name, prims in urdf_collisions(Path(urdf), names).items():
                if prims:
                    self._links[name] = (side, prims)
        self.link_frames = tuple(self._links)
        self.model = None
        self.t_s = None
        self.simulated_s = 0.0          # physics time simulated so far, s (the steps taken)
        self.events_seen: list[tuple[float, str]] = []

    # model ------------------------------------------------------------------------------
    def _xml(self, points: np.ndarray, spread_local: np.ndarray) -> str:
        """The MJCF model; ``spread_local`` (3,): the fork's spread direction, left gripper
        frame."""
        s, g = self.settings, self.geom
        contact = (f'condim="3" friction="{s.friction} 0.005 0.0001" solref="0.002 1" '
                   'solimp="0.95 0.999 0.001" margin="0.0005"')
        arm_contact = contact + ' rgba="0.45 0.45 0.5 0.35"'
        tool_contact = contact + ' rgba="0.2 0.6 0.25 1"'
        obj_contact = contact + ' rgba="0.85 0.2 0.15 1"'   # the object (red, as in Fig. 7)
        section, head, collar, blade = SHAPE_PARTS[ObjectShape(s.object_shape)]
        if s.soft_slats:
            obj = self._soft_shaft(section, obj_contact, contact)
        elif section == 'round':
            obj = [f'<geom name="object_rod" type="capsule" size="{g.rod_radius_m}" '
                   f'fromto="0 0 {g.rod_offset_m} 0 0 {g.rod_offset_m + g.rod_length_m}" '
                   f'{obj_contact}/>']
        else:
            w = g.rod_radius_m
            obj = [f'<geom name="object_rod" type="box" size="{w} {w} {0.5 * g.rod_length_m}" '
                   f'pos="0 0 {g.rod_offset_m + 0.5 * g.rod_length_m}" {obj_contact}/>']
        for name, kind, size, centre in (
                ('object_head', head, s.head_size_m,
                 g.rod_offset_m + g.rod_length_m + 0.5 * s.head_size_m[2]),
                ('object_collar', collar, s.collar_size_m, g.rod_offset_m + s.collar_position_m),
                ('object_blade', blade, s.blade_size_m, g.rod_offset_m + s.blade_position_m)):
            half = 0.5 * np.asarray(size)
            if kind == 'box':
                obj.append(f'<geom name="{name}" type="box" size="{_xyz(half)}" '
                           f'pos="0 0 {centre}" {obj_contact}/>')
            elif kind == 'disc':     # the size's first entry is the diameter, the last the width
                obj.append(f'<geom name="{name}" type="cylinder" size="{half[0]} {half[2]}" '
                           f'pos="0 0 {centre}" {obj_contact}/>')
        axis = np.asarray(s.peg_axis, dtype=float)
        axis /= np.linalg.norm(axis)
        centre = np.array([0.0, 0.0, s.peg_offset_m])
        centres = [centre] if not s.fork_width_m else \
            [centre + 0.5 * s.fork_width_m * spread_local,
             centre - 0.5 * s.fork_width_m * spread_local]
        tool = []
        for k, c in enumerate(centres):
            ends = [c - s.peg_half_length_m * axis, c + s.peg_half_length_m * axis]
            tool.append(f'<geom name="tool_peg{k}" type="capsule" size="{s.peg_radius_m}" '
                        f'fromto="{_xyz(ends[0])} {_xyz(ends[1])}" {tool_contact}/>')
            for j, end in enumerate(ends):
                tool.append(f'<geom name="tool_flange{k}{j}" type="cylinder" '
                            f'size="{s.flange_radius_m} {s.flange_half_thickness_m}" '
                            f'pos="{_xyz(end)}" zaxis="{_xyz(axis)}" {tool_contact}/>')
        if s.fork_width_m:          # the fork's bridge, behind the band
            tool.append(f'<geom name="tool_bridge" type="capsule" size="{s.peg_radius_m}" '
                        f'fromto="{_xyz(centres[0] - s.peg_half_length_m * axis)} '
                        f'{_xyz(centres[1] - s.peg_half_length_m * axis)}" {tool_contact}/>')
        links = []
        for name, (side, prims) in self._links.items():
            geoms = []
            for j, (kind, size, pose) in enumerate(prims):
                size_txt = ' '.join(f'{v:.6g}' for v in size)
                quat = ' '.join(f'{v:.8g}' for v in _quat(pose[:3, :3]))
                pos = ' '.join(f'{v:.6g}' for v in pose[:3, 3])
                geoms.append(f'<geom name="{name}_{j}" type="{kind}" size="{size_txt}" '
                             f'pos="{pos}" quat="{quat}" {arm_contact}/>')
            links.append(f'<body name="{name}" mocap="true">{"".join(geoms)}</body>')
        excludes = [f'<exclude body1="object" body2="{n}"/>' for n, (side, _) in
                    self._links.items() if side == 'right']
        excludes += [f'<exclude body1="tool" body2="{n}"/>' for n, (side, _) in
                     self._links.items() if side == 'left']
        n = len(points)
        elements = ' '.join(f'{i} {(i + 1) % n}' for i in range(n))
        pts = ' '.join(f'{v:.7f}' for v in points.ravel())
        mass = s.body_mass_kg
        mount = ' '.join(f'{v:.9g}' for v in _quat(object_mount(g)))
        centre_of_mass = _xyz(object_mount(g)[:, 2] * 0.05)     # 5 cm along the object
        return f'''<mujoco model="klwind_band">
  <option timestep="{s.timestep_s}" integrator="implicitfast" cone="elliptic" impratio="1"
          iterations="50"/>
  <visual><headlight ambient="0.45 0.45 0.45" diffuse="0.6 0.6 0.6"/>
    <global offwidth="1280" offheight="960"/></visual>
  <worldbody>
    <body name="right_target" mocap="true"/>
    <body name="left_target" mocap="true"/>
    <body name="object"><freejoint/><inertial pos="{centre_of_mass}" mass="{mass}"
        diaginertia="1e-4 1e-4 1e-4"/><frame quat="{mount}">{"".join(obj)}</frame></body>
    <body name="tool"><freejoint/><inertial pos="0 0 0" mass="{mass}"
        diaginertia="1e-4 1e-4 1e-4"/>{"".join(tool)}</body>
    {"".join(links)}
    <flexcomp name="band" type="direct" dim="1" radius="{s.band_radius_m}"
              mass="{s.band_mass_kg}" point="{pts}" element="{elements}"
              rgba="0.15 0.35 1 1">
      <contact {contact} selfcollide="auto"{' conaffinity="3"' if s.soft_slats else ''}/>
      <edge stiffness="1" damping="{s.edge_damping}"/>
    </flexcomp>
  </worldbody>
  <contact>{"".join(excludes)}</contact>
  <equality>
    <weld body1="right_target" body2="object" solref="0.002 1"/>
    <weld body1="left_target" body2="tool" solref="0.002 1"/>
  </equality>
</mujoco>'''

    def _soft_shaft(self, section: str, obj_contact: str, contact: str) -> list[str]:
        """The round shaft with a soft section (``soft_slats`` > 0): rigid ends (a cylinder and
        a sphere each, the capsule's surface), a core ``soft_slat_thickness_m`` +
        ``soft_travel_m`` thinner between them, and round it the slats, each a thin box on a
        radial slide joint with a spring (``soft_stiffness_n_per_m``), its outer face on the
        rod's radius at rest. The slats touch the band only (contype 2, which only the band's
        conaffinity has): not each other, the core they ride on, or the arms."""
        s, g = self.settings, self.geom
        if section != 'round':
            raise ValueError(f'physics setting soft_slats: a soft section needs a round shaft, '
                             f'not object_shape {s.object_shape}')
        r, z0, z1 = g.rod_radius_m, g.rod_offset_m, g.rod_offset_m + g.rod_length_m
        a, b = (z0 + v for v in s.soft_span_m)
        core = r - s.soft_slat_thickness_m - s.soft_travel_m
        if core < 0.2 * r or b > z1:
            raise ValueError(f'physics settings soft_*: the slats ({s.soft_slat_thickness_m} m) '
                             f'and their travel ({s.soft_travel_m} m) leave a core of {core:.4f} '
                             f'm in a rod of radius {r} m (at least a fifth of it), and the span '
                             f'must end on the rod (at most {g.rod_length_m} m)')
        obj = [f'<geom name="object_rod" type="sphere" size="{r}" pos="0 0 {z0}" {obj_contact}/>',
               f'<geom name="object_rod_tip" type="sphere" size="{r}" pos="0 0 {z1}" '
               f'{obj_contact}/>',
               f'<geom name="object_core" type="cylinder" size="{core} {0.5 * (b - a)}" '
               f'pos="0 0 {0.5 * (a + b)}" {obj_contact}/>']
        for name, lo, hi in (('object_rod_base', z0, a), ('object_rod_end', b, z1)):
            if hi > lo:
                obj.append(f'<geom name="{name}" type="cylinder" size="{r} {0.5 * (hi - lo)}" '
                           f'pos="0 0 {0.5 * (lo + hi)}" {obj_contact}/>')
        n, t = s.soft_slats, s.soft_slat_thickness_m
        # slats a little narrower than the polygon's side, so that pressed in they stay apart
        half_width = 0.95 * (r - t) * math.tan(math.pi / n)
        half_z, mass = 0.5 * (b - a), s.soft_slat_mass_kg
        inertia = mass * (half_width ** 2 + half_z ** 2) / 3
        slat_contact = contact.replace('condim', 'contype="2" conaffinity="0" condim')
        for k in range(n):
            phi = 2 * math.pi * k / n
            centre = (r - 0.5 * t) * np.array([math.cos(phi), math.sin(phi), 0.0])
            centre[2] = 0.5 * (a + b)
            obj.append(
                f'<body name="object_slat{k}" pos="{_xyz(centre)}" '
                f'quat="{math.cos(0.5 * phi):.9g} 0 0 {math.sin(0.5 * phi):.9g}">'
                f'<joint name="object_slat{k}" type="slide" axis="1 0 0" '
                f'stiffness="{s.soft_stiffness_n_per_m}" damping="{s.soft_damping_n_s_per_m}" '
                f'range="{-s.soft_travel_m} {0.25 * s.soft_travel_m}" limited="true"/>'
                f'<inertial pos="0 0 0" mass="{mass}" diaginertia="{inertia} {inertia} '
                f'{inertia}"/>'
                f'<geom name="object_slat{k}" type="box" size="{0.5 * t} {half_width} {half_z}" '
                f'{slat_contact} rgba="0.95 0.75 0.4 1"/></body>')
        return obj

    def _build(self, right_pose, left_pose, links) -> None:
        import mujoco
        s, g = self.settings, self.geom
        points, across = starting_band(g, s, right_pose, left_pose, self.start.turns)
        points = _resample_closed(points, s.nodes)
        try:
            self.model = mujoco.MjModel.from_xml_string(
                self._xml(points, left_pose[:3, :3].T @ across))
        except ValueError as exc:
            raise ValueError(f'physics world: MuJoCo refused the model: {exc}') from None
        m = self.model
        rest_loop = rest_loop_m(g, s)
        rest_edge = rest_loop / s.nodes
        m.flexedge_length0[:] = rest_edge
        m.flex_edgestiffness[:] = s.band_ea_n / rest_edge
        self.rest_loop_m = rest_loop
        self.data = mujoco.MjData(m)
        self._ids = {name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
                     for name in ('right_target', 'left_target', 'object', 'tool',
                                  *self._links)}
        self._mocap = {name: m.body_mocapid[i] for name, i in self._ids.items()
                       if m.body_mocapid[i] >= 0}
        # the targets in the order :meth:`_poses` gives them; when that is the mocap bodies'
        # own order (it is), the step loop copies whole arrays instead of fancy indexing
        names = ('right_target', 'left_target', *self._links)
        self._target_ids = np.array([self._mocap[n] for n in names])
        self._targets_whole = (len(names) == m.nmocap
                               and np.array_equal(self._target_ids, np.arange(m.nmocap)))
        # a body's geoms and its children's (the soft section's slats are the object's)
        self._object_geoms, self._tool_geoms = (
            {i for i in range(m.ngeom) if m.body_rootid[m.geom_bodyid[i]] == self._ids[body]}
            for body in ('object', 'tool'))
        self._slat_qpos = np.array([m.jnt_qposadr[mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_JOINT, f'object_slat{k}')] for k in range(s.soft_slats)],
            dtype=int)
        self._side_geoms = {side: [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f'{n}_{j}')
                                   for n, (sd, prims) in self._links.items() if sd == side
                                   for j in range(len(prims))]
                            for side in ('right', 'left')}
        # which body a geom belongs to, by lookup (the contact scan runs every 5 steps)
        self._geom_owner = np.zeros(m.ngeom, dtype=np.int8)
        self._geom_owner[sorted(self._object_geoms)] = OWNER_OBJECT
        self._geom_owner[sorted(self._tool_geoms)] = OWNER_TOOL
        # the arm-overlap pairs, in the order they were always checked
        pairs = [(a, b) for a in self._side_geoms['right']
                 for b in self._side_geoms['left'] + sorted(self._tool_geoms)]
        self._overlap_a = np.array([a for a, _ in pairs], dtype=int)
        self._overlap_b = np.array([b for _, b in pairs], dtype=int)
        self._overlap_reach_sq = (m.geom_rbound[self._overlap_a]
                                  + m.geom_rbound[self._overlap_b]) ** 2
        self._set_targets(right_pose, left_pose, links)
        d = self.data
        for body, pose in (('object', right_pose), ('tool', left_pose)):
            adr = m.jnt_qposadr[m.body_jntadr[self._ids[body]]]
            d.qpos[adr:adr + 3] = pose[:3, 3]
            d.qpos[adr + 3:adr + 7] = _quat(pose[:3, :3])
        mujoco.mj_forward(m, d)
        self._last_contact = {'object': 0.0, 'tool': 0.0}
        self._active: set[str] = set()
        self._slip_ref = None

    def _poses(self, right_pose, left_pose, links) -> tuple[np.ndarray, np.ndarray]:
        """The mocap targets, positions (n, 3) and unit quaternions (n, 4) in the order of
        ``_target_ids``: both grippers, then the arm links."""
        import mujoco
        poses = np.array((right_pose, left_pose, *(links[name] for name in self._links)))
        rot = poses[:, :3, :3].reshape(len(poses), 9)
        quat = np.empty((len(poses), 4))
        for k in range(len(poses)):
            mujoco.mju_mat2Quat(quat[k], rot[k])
        return poses[:, :3, 3].copy(), quat

    def _set_targets(self, right_pose, left_pose, links) -> None:
        self._targets = self._poses(right_pose, left_pose, links)
        self.data.mocap_pos[self._target_ids] = self._targets[0]
        self.data.mocap_quat[self._target_ids] = self._targets[1]

    # the interface ----------------------------------------------------------------------
    def update(self, right_pose: np.ndarray, left_pose: np.ndarray, t_s: float,
               links: dict[str, np.ndarray] | None = None) -> BandState:
        """Simulate up to ``t_s`` with the grippers moving to these poses (and the arm links
        to ``links``, by URDF frame name); the band state then."""
        import mujoco
        links = links or {}
        missing = [n for n in self._links if n not in links]
        if missing:
            raise ValueError(f'physics world: no pose for the links {missing}')
        if self.model is None:
            self._build(right_pose, left_pose, links)
            self.t_s = float(t_s)
            return self._state(right_pose, left_pose)
        m, d = self.model, self.data
        span = min(max(float(t_s) - self.t_s, 0.0), MAX_GAP_S)
        steps = int(round(span / m.opt.timestep))
        goal = self._poses(right_pose, left_pose, links)
        ids = self._target_ids
        (p0, q0), (p1, q1) = self._targets, goal
        q1 = np.where((np.sum(q0 * q1, axis=1) < 0)[:, None], -q1, q1)   # the short way
        if self.tug is not None:
            self._pull(right_pose)
        t0 = d.time         # MuJoCo resets its clock on a divergence: name the time from here
        # positions linearly, orientations by normalised lerp: within one update (10 ms at
        # 100 Hz) the rotation is small and nlerp is slerp to well under a microradian. Every
        # step's targets at once (the same arithmetic as step by step, to the bit)
        a = ((np.arange(steps) + 1) / steps)[:, None, None]
        pos = p0 + a * (p1 - p0)
        quat = q0 + a * (q1 - q0)
        quat = quat / np.linalg.norm(quat, axis=2, keepdims=True)
        whole = self._targets_whole
        mocap_pos, mocap_quat = d.mocap_pos, d.mocap_quat
        for j in range(steps):
            if whole:
                mocap_pos[:] = pos[j]
                mocap_quat[:] = quat[j]
            else:
                mocap_pos[ids] = pos[j]
                mocap_quat[ids] = quat[j]
            mujoco.mj_step(m, d)
            if j % 5 == 4 or j == steps - 1:
                self._check_finite(t0 + (j + 1) * m.opt.timestep)
                contacts = self._note_contacts(d.time)
        self._targets = goal
        self.t_s = max(self.t_s, float(t_s))
        self.simulated_s += steps * m.opt.timestep
        # the last scan was of the state reported: it is not made twice
        return self._state(right_pose, left_pose, contacts if steps else None)

    def _pull(self, right_pose: np.ndarray) -> None:
        """The tug's forces on the band's nodes for this update (zero outside its window)."""
        tug, d = self.tug, self.data
        bodies = self.model.flex_vertbodyid
        if not tug.at_s <= self.t_s < tug.at_s + tug.duration_s:
            if self._tug_nodes is not None:
                d.xfrc_applied[bodies[self._tug_nodes], :3] = 0.0
            return
        base, u = rod_axis(right_pose, self.geom)
        if self._tug_nodes is None:
            rel = d.flexvert_xpos - base
            along = rel @ u
            near = np.linalg.norm(rel - along[:, None] * u, axis=1) < tug.radius_m
            self._tug_nodes = np.flatnonzero(near & (along > tug.beyond_m))
        if len(self._tug_nodes):
            d.xfrc_applied[bodies[self._tug_nodes], :3] = tug.force_n / len(self._tug_nodes) * u

    def _check_finite(self, t_s: float) -> None:
        """PhysicsDiverged if MuJoCo met an unstable acceleration or a NaN; ``t_s`` is
        MuJoCo's simulated time at this step (it resets its own on the divergence), so the
        message names when it diverged, to within the 5 steps between checks."""
        import mujoco
        d = self.data
        if d.warning[mujoco.mjtWarning.mjWARN_CNSTRFULL].number:
            # MuJoCo then drops constraints and goes on: the band passes through what it
            # touches, silently
            raise PhysicsDiverged(
                f'physics world: MuJoCo ran out of memory for the contacts at t = {t_s:.3f} s '
                f'({self.settings.nodes} band nodes): use fewer nodes')
        if d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number or \
                not np.isfinite(d.qpos).all():
            raise PhysicsDiverged(
                f'physics world: the simulation diverged at t = {t_s:.3f} s (NaN or '
                f'unstable acceleration); try a smaller timestep_s than '
                f'{self.settings.timestep_s} s or a heavier band')

    # measurements -----------------------------------------------------------------------
    def _contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Band elements touching the object and the tool, in MuJoCo's contact order."""
        c = self.data.contact
        if not len(c.geom):
            return np.zeros(0, int), np.zeros(0, int)
        return _band_contacts(np.asarray(c.flex), np.asarray(c.geom), np.asarray(c.elem),
                              self._geom_owner)

    def _note_contacts(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Scan the contacts (:meth:`_contacts`, returned) and note the time of any."""
        on_object, on_tool = contacts = self._contacts()
        if len(on_object):
            self._last_contact['object'] = t
        if len(on_tool):
            self._last_contact['tool'] = t
        return contacts

    def band(self) -> np.ndarray:
        """The band's vertices (nodes, 3), m."""
        return self.data.flexvert_xpos.copy()

    def tension_n(self) -> float:
        """Median edge tension, N (0 where an edge is shorter than its rest length)."""
        m, d = self.model, self.data
        stretch = np.sort(np.maximum(d.flexedge_length - m.flexedge_length0, 0.0))
        # np.median's arithmetic without its overhead (a sixth of an update's own work)
        n = len(stretch)
        median = stretch[n // 2] if n % 2 else (stretch[n // 2 - 1] + stretch[n // 2]) / 2.0
        return float(median * m.flex_edgestiffness[0])

    def weld_error(self) -> tuple[float, float]:
        """Largest position (m) and angle (rad) error of object and tool against their
        grippers."""
        d = self.data
        worst_p, worst_a = 0.0, 0.0
        for body, target in (('object', 'right_target'), ('tool', 'left_target')):
            i, k = self._ids[body], self._mocap[target]
            gap = d.xpos[i] - d.mocap_pos[k]
            worst_p = max(worst_p, math.sqrt(gap.dot(gap)))      # np.linalg.norm's arithmetic
            q = d.xquat[i]
            dot = min(abs(float(np.dot(q, d.mocap_quat[k]))), 1.0)
            worst_a = max(worst_a, 2 * math.acos(dot))
        return worst_p, worst_a

    def _arms_overlap(self) -> bool:
        """Whether a right-arm geom penetrates a left-arm or tool geom. Only the pairs whose
        bounding spheres overlap are asked of MuJoCo: the others cannot touch, so the answer
        is the same as asking all of them (180 distances an update, most of its cost)."""
        import mujoco
        m, d = self.model, self.data
        apart = d.geom_xpos[self._overlap_a] - d.geom_xpos[self._overlap_b]
        # squared distances against squared reaches: no square roots
        near = np.einsum('ij,ij->i', apart, apart) < self._overlap_reach_sq
        for k in np.flatnonzero(near):
            if mujoco.mj_geomDistance(m, d, int(self._overlap_a[k]), int(self._overlap_b[k]),
                                      0.01, None) < 0:
                return True
        return False

    def contact_polygon(self, contacts=None, band=None) -> np.ndarray | None:
        """The paper's 7-vertex contact polygon from the simulated contacts: 3 vertices on
        the tool (ends and middle of the band's contact arc there), 3 on the object, 1 in the
        middle of the strand from the object back to the tool. None without contact on both.
        ``contacts`` (from :meth:`_contacts`) and ``band`` spare scanning them again."""
        on_object, on_tool = self._contacts() if contacts is None else contacts
        if not len(on_object) or not len(on_tool):
            return None
        band = self.band() if band is None else band
        n = len(band)

        def arc(elems):
            """The contact elements as one arc along the ring: (first, middle, last) vertex."""
            idx = sorted(set(int(e) for e in elems))
            # the largest gap between contact elements is where the arc is open
            gaps = np.diff(idx + [idx[0] + n])
            start = idx[(int(np.argmax(gaps)) + 1) % len(idx)]
            length = n - int(gaps.max()) + 1
            return [start % n, (start + length // 2) % n, (start + length - 1) % n]

        tool, obj = arc(on_tool), arc(on_object)
        # the returning strand runs from the object arc's end to the tool arc's start
        a, b = obj[2], tool[0]
        middle = (a + ((b - a) % n) // 2) % n
        return band[[tool[0], tool[1], tool[2], obj[0], obj[1], obj[2], middle]]

    def render(self, width: int = 640, height: int = 480, azimuth_deg: float = 200.0,
               elevation_deg: float = -20.0, distance_m: float = 0.6,
               lookat=None) -> np.ndarray:
        """An offscreen picture (height, width, 3) uint8 of the scene now: band (blue), object
        (red), tool (green), the arms' collision geometry (grey, translucent), looking at the
        middle of band and object (or at ``lookat``, (3,) m). Needs OpenGL (EGL here);
        RuntimeError where there is none."""
        import mujoco
        if self.model is None:
            raise RuntimeError('physics world: nothing to render before the first update')
        try:
            renderer = mujoco.Renderer(self.model, height, width)
        except Exception as exc:          # noqa: BLE001 (no GL context: say so plainly)
            raise RuntimeError(f'physics world: no offscreen OpenGL here ({exc})') from None
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        obj = self.data.xpos[self._ids['object']]
        camera.lookat[:] = (0.5 * (obj + self.band().mean(axis=0)) if lookat is None
                            else np.asarray(lookat, dtype=float))
        camera.distance, camera.azimuth, camera.elevation = distance_m, azimuth_deg, \
            elevation_deg
        renderer.update_scene(self.data, camera)
        image = renderer.render()
        renderer.close()
        return image

    def _state(self, right_pose: np.ndarray, left_pose: np.ndarray,
               contacts: tuple[np.ndarray, np.ndarray] | None = None) -> BandState:
        """The band state now; ``contacts``: :meth:`_contacts` of this state, if scanned."""
        s, g, d = self.settings, self.geom, self.data
        band = self.band()
        rod = rod_polyline(right_pose, g)
        value = gli(band, rod, closed_a=True)
        tension = self.tension_n()
        events = []
        if contacts is None:
            contacts = self._contacts()
        on_object = contacts[0]
        t = d.time
        weld_p, weld_a = self.weld_error()
        # slack ends only once the tension is back at twice the threshold, so a band that
        # hovers at the threshold does not report slack every tick
        slack_level = s.slack_tension_n * (2.0 if 'slack' in self._active else 1.0)
        conditions = {
            'slack': tension < slack_level,
            'contact_loss': (t - self._last_contact['object'] > s.contact_loss_s
                             or t - self._last_contact['tool'] > s.contact_loss_s),
            'off_rod': abs(value) < 0.5 and not len(on_object),
            'collision': (weld_p > s.weld_error_m or weld_a > s.weld_error_rad
                          or self._arms_overlap()),
        }
        compression = None
        if s.soft_slats:
            # the soft section's radial compression: how far its slats are pressed in, on
            # average; crushed once past the limit, and so it stays (a crushed tube does not
            # come back)
            compression = float(np.mean(np.maximum(-d.qpos[self._slat_qpos], 0.0)))
            conditions['crushed'] = 'crushed' in self._active or compression > s.soft_crush_m
        if len(on_object):
            base, u = rod_axis(right_pose, g)
            axial = float(np.mean((band[np.unique(on_object)] - base) @ u))
            if self._slip_ref is None:
                self._slip_ref = axial
            conditions['slip'] = abs(axial - self._slip_ref) > s.slip_m
        else:
            conditions['slip'] = False
        for name, now in conditions.items():
            if now and name not in self._active:
                events.append(name)
                self.events_seen.append((t, name))
            if now:
                self._active.add(name)
            else:
                self._active.discard(name)
        poly = self.contact_polygon(contacts, band) if self.report_contact_polygon else None
        return BandState(band=band, rod=rod, gli=value,
                         hand_distance_m=hand_distance(right_pose, left_pose), events=events,
                         tension_n=tension, object_compression_m=compression,
                         contact_polygon=poly,
                         contact_gli=None if poly is None else gli(poly, rod, closed_a=True))
