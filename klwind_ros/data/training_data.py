"""Demonstration bags -> training arrays (no ROS): right-arm positions and velocities at the
model rate, with the GLI and hand distance of every sample.

Per bag: the joint states on ``/robot/joint_states`` are merged by name; the messages with
all seven right-arm joints are kept (the one-name gripper messages are skipped). Velocities
come from the messages, or by central differences where the messages have none. Everything
is resampled to ``rate_hz`` on a uniform grid of header-stamp time by linear interpolation.
Where the bag has band polygons (``/klwind/band``), the GLI of each is computed with the
object from FK and interpolated to the grid; the hand distance comes from FK at every sample.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.band.levels import set_levels
from ..core.band.scene import SceneGeometry
from ..core.robot.joints import LEFT_ARM, RIGHT_ARM
from ..core.robot.kinematics import BaxterKinematics
from . import bagio
from .band_series import read_band_series

MIN_DURATION_S = 1.0


@dataclass
class Demo:
    """One demonstration at the model rate."""

    path: Path
    sha256: str                   # of its .mcap file(s), for the model's provenance
    t_s: np.ndarray               # (N,)
    position: np.ndarray          # (N, 7) rad
    velocity: np.ndarray          # (N, 7) rad/s
    hand_distance_m: np.ndarray   # (N,)
    gli: np.ndarray | None        # (N,), None without band polygons
    velocity_source: str          # 'messages' or 'differences'
    unpaired_polygons: int = 0    # band polygons left out: no joint state near their stamp

    @property
    def observations(self) -> np.ndarray:
        """(N, 14): positions then velocities."""
        return np.hstack([self.position, self.velocity])


def bag_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    for mcap in bagio.mcap_files(path):
        digest.update(mcap.read_bytes())
    return digest.hexdigest()


def bag_origin(path: str | os.PathLike) -> dict | None:
    """Where a bag was made, from the ``demos.json`` manifest beside it that lists it (what
    ``demos`` writes): ``{'world', 'scene', 'manifest'}``, the world ``kinematic`` where
    the manifest names none (the sets made before the physics world). None for a bag no
    manifest lists (a recording of a real robot)."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    manifest = folder.parent / 'demos.json'
    try:
        data = json.loads(manifest.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or not isinstance(data.get('demos'), list):
        return None
    if folder.name not in {d.get('name') for d in data['demos'] if isinstance(d, dict)}:
        return None
    return {'world': str(data.get('world', 'kinematic')), 'scene': data.get('scene'),
            'manifest': str(manifest)}


def check_one_origin(bags) -> None:
    """ValueError naming two of ``bags`` that were made in different worlds or scenes (by
    their manifests): trained together, their demonstrations blend into winding levels
    neither reaches. Bags without a manifest are not compared."""
    first = None
    for bag in bags:
        origin = bag_origin(bag)
        if origin is None:
            continue
        if first is None:
            first = (bag, origin)
            continue
        if origin['world'] != first[1]['world']:
            raise ValueError(f'{first[0]} ({first[1]["world"]} world) and {bag} '
                             f'({origin["world"]} world): demonstrations of two worlds in one '
                             'training blend their winding levels; train them apart')
        if origin['scene'] != first[1]['scene']:
            raise ValueError(f'{first[0]} (scene of {first[1]["manifest"]}) and {bag} (scene '
                             f'of {origin["manifest"]}): demonstrations of two scenes in one '
                             'training; train them apart')


def load_demo(path: str | os.PathLike, rate_hz: float, geom: SceneGeometry,
              kin: BaxterKinematics | None = None) -> Demo:
    """Read, check and resample one demonstration bag.

    Raises
    ------
    BagError
        Naming the bag and the problem: not a bag, truncated, no joint states, missing
        right-arm joints, non-finite positions, stamps going backwards, shorter than 1 s.
    """
    path = Path(path)
    kin = kin or BaxterKinematics()
    series = bagio.read_joint_states(path, RIGHT_ARM + LEFT_ARM)
    pos = series.position
    if not np.all(np.isfinite(pos)):
        bad = int(np.argwhere(~np.isfinite(pos))[0, 0])
        raise bagio.BagError(f'{path}: non-finite joint positions in message {bad}')
    t = series.stamp_ns.astype(np.float64) * 1e-9
    if np.all(series.stamp_ns == 0):
        t = series.log_time_ns.astype(np.float64) * 1e-9     # stamps unset: receive times
    steps = np.diff(t)
    if np.any(steps < 0):
        bad = int(np.argmax(steps < 0)) + 1
        raise bagio.BagError(f'{path}: timestamps go backwards at message {bad} '
                             f'({steps[bad - 1] * 1e3:.3f} ms)')
    keep = np.concatenate([[True], steps > 0])              # duplicate stamps: keep first
    t, pos = t[keep], pos[keep]
    duration = t[-1] - t[0]
    if duration < MIN_DURATION_S:
        raise bagio.BagError(f'{path}: demonstration lasts {duration:.3f} s, less than '
                             f'{MIN_DURATION_S:g} s')
    if series.velocity is not None and np.all(np.isfinite(series.velocity)):
        vel, source = series.velocity[keep][:, :7], 'messages'
    else:
        vel, source = np.gradient(pos[:, :7], t, axis=0), 'differences'
    grid = t[0] + np.arange(int(np.floor(duration * rate_hz)) + 1) / rate_hz
    resample = lambda a: np.column_stack([np.interp(grid, t, a[:, j])  # noqa: E731
                                          for j in range(a.shape[1])])
    right, left, velocity = resample(pos[:, :7]), resample(pos[:, 7:]), resample(vel)
    hand = np.array([kin.hand_distance(r, lft) for r, lft in zip(right, left)])
    gli, unpaired = None, 0
    if bagio.BAND_TOPIC in bagio.summarize(path)['topics']:
        # a polygon whose joint state is missing is left out (and counted), not the bag
        band = read_band_series(path, geom, kin, skip_unpaired=True, joints=series)
        unpaired = band.unpaired
        gli = np.interp(grid, band.stamp_ns * 1e-9, band.gli)
    return Demo(path, bag_sha256(path), grid - grid[0], right, velocity, hand, gli, source,
                unpaired)


def winding_levels(demos: list[Demo]) -> dict:
    """GLI levels of the hooked band, of one winding and of two, measured in the demos
    (:func:`klwind_ros.core.band.levels.set_levels`)."""
    return set_levels([(d.t_s, d.gli) for d in demos])


def demo_tracks(bags, rate_hz: float, geom: SceneGeometry, kin: BaxterKinematics | None = None):
    """The demonstrations as :class:`~klwind_ros.core.control.baselines.DemoTrack` at the
    model rate (for the replay baselines)."""
    from ..core.control.baselines import DemoTrack
    tracks = []
    for bag in bags:
        demo = load_demo(bag, rate_hz, geom, kin)
        if demo.gli is None:
            raise bagio.BagError(f'{bag}: no band polygons: a replay needs the GLI')
        tracks.append(DemoTrack(demo.position, demo.hand_distance_m, demo.gli))
    return tracks
