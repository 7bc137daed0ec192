"""Scene geometry of the winding task (paper Fig. 5): the object polyline and the band polygon.

Conventions (base frame of the robot, metres):

- The object is a rod held by the right gripper. It starts ``rod_offset_m`` beyond the
  gripper frame's origin, along the gripper's approach axis (the frame's z axis), and is
  ``rod_length_m`` long. Its polyline has ``rod_segments`` equal segments (paper: 7).
- The band is a closed polygon: ``tool_vertices_m`` fixed in the left gripper frame, then the
  contact vertices on the rod, then one middle vertex on the robot-body side, and back to the
  tool. On the rod the band is a helix on the rod surface. It starts at ``hook_position_m``,
  on the side facing the tool, and makes ``hook_turns + phi`` turns toward the free end
  (``winding_pitch_m`` per turn), with a vertex every ``helix_step_deg``. ``phi`` is the
  winding progress in turns. The helix then runs along the surface to the free end and leaves
  the rod ``end_clearance_m`` past it. A strand that leaves the rod facing the tool or past its
  end never crosses the rod axis, so the GLI is continuous in ``phi``.
- Hand distance H: the distance between the origins of the two gripper frames (m).

The band is taut while H is at least ``rest_length_m``; a strand that passes closer than the
rod radius to the rod axis would cut through the rod (contact lost).
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..vec3 import cross
from ..yaml_map import read_mapping, section

SCENE_EVENTS = ('slack', 'contact_loss')


@dataclass(frozen=True)
class SceneGeometry:
    """Geometry of rod, band and tool; see the module docstring for the conventions."""

    rod_length_m: float = 0.16
    rod_radius_m: float = 0.015
    rod_offset_m: float = 0.0
    rod_direction: tuple = (0.0, 0.0, 1.0)
    rod_segments: int = 7
    tool_vertices_m: tuple = ((0.0, 0.015, 0.0), (0.0, 0.0, 0.0), (0.0, -0.015, 0.0))
    hook_position_m: float = 0.03
    hook_turns: float = 1.15
    winding_pitch_m: float = 0.02
    helix_step_deg: float = 30.0
    end_clearance_m: float = 0.01
    middle_offset_m: tuple = (-0.03, 0.0, -0.03)
    rest_length_m: float = 0.12
    extra: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        _check_types(self)
        problems = []
        for name in ('rod_length_m', 'rod_radius_m', 'winding_pitch_m', 'helix_step_deg',
                     'rest_length_m'):
            if not getattr(self, name) > 0:
                problems.append(f'{name} must be > 0, got {getattr(self, name)}')
        if not 0 < self.helix_step_deg <= 45:
            problems.append(f'helix_step_deg must be in (0, 45] (longer chords cut through '
                            f'the rod), got {self.helix_step_deg}')
        if self.rod_segments < 1:
            problems.append(f'rod_segments must be >= 1, got {self.rod_segments}')
        if not 0 <= self.hook_position_m < self.rod_length_m:
            problems.append(f'hook_position_m must be in [0, rod_length_m), got '
                            f'{self.hook_position_m}')
        direction = np.asarray(self.rod_direction, dtype=float)
        if direction.shape != (3,) or not np.all(np.isfinite(direction)) or \
                np.linalg.norm(direction) < 1e-6:
            problems.append(f'rod_direction must be a 3-vector (the object axis in the right '
                            f'gripper frame), got {self.rod_direction}')
        if np.asarray(self.tool_vertices_m, dtype=float).reshape(-1, 3).shape[0] < 1:
            problems.append('tool_vertices_m needs at least one vertex')
        if problems:
            raise ValueError('scene geometry: ' + '; '.join(problems))

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d.pop('extra')
        d['tool_vertices_m'] = [list(v) for v in self.tool_vertices_m]
        d['middle_offset_m'] = list(self.middle_offset_m)
        # the default is left out, so that the manifests and models written before the
        # setting existed read back equal to the scene they were made with
        if tuple(float(x) for x in self.rod_direction) == (0.0, 0.0, 1.0):
            d.pop('rod_direction')
        else:
            d['rod_direction'] = list(self.rod_direction)
        return d


def _check_types(geom: SceneGeometry) -> None:
    """ValueError naming the first field whose value is not of its kind: a finite number
    (not a boolean) for the float fields, a whole number for the integer ones, finite
    3-vectors for the vector ones (``tool_vertices_m``: one or more)."""
    for f in dataclasses.fields(geom):
        value, kind = getattr(geom, f.name), type(f.default)
        if f.name == 'extra':
            continue
        if kind in (int, float):
            whole = isinstance(value, int) and not isinstance(value, bool)
            if kind is int and not whole:
                raise ValueError(f'scene geometry: {f.name} must be a whole number, got '
                                 f'{value!r}')
            if not (whole or isinstance(value, float)) or not math.isfinite(value):
                raise ValueError(f'scene geometry: {f.name} must be a finite number, got '
                                 f'{value!r}')
            continue
        try:
            vec = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            vec = None
        ok = vec is not None and vec.size > 0 and \
            np.all(np.isfinite(vec)) and (vec.shape == (3,) or (
                f.name == 'tool_vertices_m' and vec.ndim == 2 and vec.shape[1] == 3))
        if not ok or any(isinstance(v, bool) for v in np.ravel(np.asarray(value, object))):
            shape = 'one or more [x, y, z]' if f.name == 'tool_vertices_m' else '[x, y, z]'
            raise ValueError(f'scene geometry: {f.name} must be {shape} of finite numbers, '
                             f'got {value!r}')


def load_scene(path: str | Path) -> SceneGeometry:
    """Read ``scene`` geometry from a YAML file (``config/scene.yaml``): its ``scene:``
    section, or the whole file where it has none."""
    path = Path(path)
    data = read_mapping(path, 'scene geometry')
    if 'scene' in data:
        data = section(data, 'scene', path)
    try:
        return scene_from_dict(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{path}: {exc}') from None


def scene_from_dict(data: dict) -> SceneGeometry:
    """A SceneGeometry from a plain dict (a YAML file's or a model header's)."""
    known = {f.name for f in dataclasses.fields(SceneGeometry)} - {'extra'}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f'unknown scene keys {unknown}')
    data = dict(data)
    for key in ('tool_vertices_m', 'middle_offset_m', 'rod_direction'):
        if isinstance(data.get(key), (list, tuple)):      # else the check names the field
            data[key] = tuple(tuple(v) if isinstance(v, list) else v for v in data[key])
    return SceneGeometry(**data)


def object_mount(geom: SceneGeometry) -> np.ndarray:
    """Rotation (3, 3) from the object frame (z along the rod) to the right gripper frame:
    the identity for a rod along the approach axis, else the shortest turn of z onto
    ``rod_direction`` (a rod held crosswise in the fingers). Read-only: it is computed once
    per direction, since the winding world asks for it five times a sample."""
    return _mount(tuple(float(x) for x in geom.rod_direction))


@functools.lru_cache(maxsize=16)
def _mount(direction: tuple) -> np.ndarray:
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s, c = np.linalg.norm(axis), float(np.dot(z, d))
    if s < 1e-12:
        mount = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        k = axis / s
        kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        mount = np.eye(3) + s * kx + (1.0 - c) * kx @ kx
    mount.setflags(write=False)
    return mount


def object_frame(right_pose: np.ndarray, geom: SceneGeometry) -> np.ndarray:
    """Orientation (3, 3) of the object in the base frame: its z along the rod."""
    return right_pose[:3, :3] @ object_mount(geom)


def rod_axis(right_pose: np.ndarray, geom: SceneGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Base point (3,) and unit direction (3,) of the rod from the right gripper pose (4, 4)."""
    u = object_frame(right_pose, geom)[:, 2]
    return right_pose[:3, 3] + geom.rod_offset_m * u, u


def rod_polyline(right_pose: np.ndarray, geom: SceneGeometry) -> np.ndarray:
    """The object polyline, shape (rod_segments + 1, 3), from the rod base to its free end."""
    base, u = rod_axis(right_pose, geom)
    return base + _rod_stations(geom.rod_length_m, geom.rod_segments)[:, None] * u


@functools.lru_cache(maxsize=16)
def _rod_stations(length_m: float, segments: int) -> np.ndarray:
    """The vertices' distances along the rod (segments + 1,), m; read-only and computed once
    (the physics world asks for the rod at every update)."""
    s = np.linspace(0.0, length_m, segments + 1)
    s.setflags(write=False)
    return s


def tool_points(left_pose: np.ndarray, geom: SceneGeometry) -> np.ndarray:
    """Tool vertices in the base frame, shape (n_tool, 3)."""
    local = np.asarray(geom.tool_vertices_m, dtype=float).reshape(-1, 3)
    return local @ left_pose[:3, :3].T + left_pose[:3, 3]


def hand_distance(right_pose: np.ndarray, left_pose: np.ndarray) -> float:
    """Distance (m) between the two gripper frame origins."""
    return float(np.linalg.norm(right_pose[:3, 3] - left_pose[:3, 3]))


def band_polygon(right_pose: np.ndarray, left_pose: np.ndarray, phi: float,
                 geom: SceneGeometry) -> np.ndarray:
    """The band's contact polygon (closed; the last vertex joins the first), shape (n, 3).

    Parameters
    ----------
    right_pose, left_pose : (4, 4) gripper poses in the base frame.
    phi : winding progress, turns (>= 0).
    """
    base, u = rod_axis(right_pose, geom)
    tool = tool_points(left_pose, geom)
    target = tool.mean(axis=0)
    # the side of the rod facing the tool: the tool direction without its axial part
    to_tool = target - (base + geom.hook_position_m * u)
    e_t = to_tool - np.dot(to_tool, u) * u
    norm = np.linalg.norm(e_t)
    if norm < 1e-9:       # tool on the rod axis: any side will do, pick a stable one
        e_t = cross(u, [0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else cross(u, [1.0, 0, 0])
        norm = np.linalg.norm(e_t)
    e_t /= norm
    e_b = cross(u, e_t)
    turns = geom.hook_turns + max(float(phi), 0.0)
    theta_end = 2 * np.pi * turns
    step = np.radians(geom.helix_step_deg)
    theta = np.append(np.arange(0.0, theta_end, step), theta_end)
    s = geom.hook_position_m + geom.winding_pitch_m * theta / (2 * np.pi)
    s = np.minimum(s, geom.rod_length_m)
    radial = np.cos(theta)[:, None] * e_t + np.sin(theta)[:, None] * e_b
    helix = base + s[:, None] * u + geom.rod_radius_m * radial
    end = base + geom.rod_length_m * u + geom.rod_radius_m * radial[-1]
    past = base + (geom.rod_length_m + geom.end_clearance_m) * u
    middle = 0.5 * (past + tool[0]) + np.asarray(geom.middle_offset_m, dtype=float)
    return np.vstack([tool[::-1], helix, end, past, middle])


def strand_cuts_rod(band: np.ndarray, right_pose: np.ndarray, geom: SceneGeometry,
                    tolerance: float = 0.5) -> bool:
    """Whether a straight band segment passes through the rod (closer than
    ``tolerance * rod_radius_m`` to its axis, within its length)."""
    base, u = rod_axis(right_pose, geom)
    a = band
    b = np.roll(band, -1, axis=0)
    limit = tolerance * geom.rod_radius_m
    near = _may_come_within(a, b, base, u, geom.rod_length_m, limit)
    if not near.any():
        return False
    return bool(np.any(_segment_axis_distance(a[near], b[near], base, u, geom.rod_length_m)
                       < limit))


def _may_come_within(a: np.ndarray, b: np.ndarray, base: np.ndarray, u: np.ndarray,
                     length: float, limit: float, margin: float = 1e-9) -> np.ndarray:
    """Which segments a[k]-b[k] (n, 3) have a point within ``length`` along the axis and
    nearer than ``limit`` to it, (n,) bool, exactly (the closest point of the segment's
    part within the axis length; ``margin`` m of slack for rounding). A pre-filter for the
    dense sampling of :func:`_segment_axis_distance`, which runs at every sample of a
    demonstration (1 kHz): every segment it would find is kept."""
    d, w = b - a, a - base
    du, wu = d @ u, w @ u
    p1, p0 = d - du[:, None] * u, w - wu[:, None] * u      # parts normal to the axis
    with np.errstate(divide='ignore', invalid='ignore'):
        # the segment's part within [0, length] along the axis, as an interval of lambda
        l0, l1 = (-margin - wu) / du, (length + margin - wu) / du
        lo = np.where(du != 0, np.minimum(l0, l1), np.where(
            (wu >= -margin) & (wu <= length + margin), 0.0, np.inf))
        hi = np.where(du != 0, np.maximum(l0, l1), 1.0)
        lo, hi = np.maximum(lo, 0.0), np.minimum(hi, 1.0)
        pp = np.einsum('ij,ij->i', p1, p1)
        best = np.where(pp > 0, -np.einsum('ij,ij->i', p0, p1) / pp, 0.0)
    lam = np.clip(best, lo, np.maximum(lo, hi))
    distance = np.linalg.norm(p0 + np.where(np.isfinite(lam), lam, 0.0)[:, None] * p1, axis=1)
    return (lo <= hi) & (distance < limit + margin)


def _segment_axis_distance(a: np.ndarray, b: np.ndarray, base: np.ndarray, u: np.ndarray,
                           length: float, samples: int = 33) -> np.ndarray:
    """Smallest distance of each segment a[k]-b[k] to the axis segment, by dense sampling
    (exact enough for a check with a tolerance of half a radius)."""
    lam = np.linspace(0.0, 1.0, samples)
    pts = a[:, None, :] + lam[None, :, None] * (b - a)[:, None, :]
    rel = pts - base
    axial = rel @ u
    inside = (axial >= 0) & (axial <= length)
    radial = np.linalg.norm(rel - axial[..., None] * u, axis=-1)
    radial = np.where(inside, radial, np.inf)
    return radial.min(axis=1)


def compatibility_events(band: np.ndarray, right_pose: np.ndarray, left_pose: np.ndarray,
                         geom: SceneGeometry) -> list[str]:
    """The paper's compatibility constraint: 'slack' if the hands are closer than the band's
    rest length, 'contact_loss' if a strand cuts through the rod."""
    events = []
    if hand_distance(right_pose, left_pose) < geom.rest_length_m:
        events.append('slack')
    if strand_cuts_rod(band, right_pose, geom):
        events.append('contact_loss')
    return events
