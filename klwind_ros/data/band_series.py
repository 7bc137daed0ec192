"""A bag's band polygons as a time series of GLI, hand distance and events (no ROS).

Each band polygon is paired with the joint state whose header stamp is nearest its own,
within ``STAMP_TOLERANCE_NS`` (mock_baxter stamps the band with the joint state it was
computed from, so the two are equal; a real sensor stamps its own measurement time, which no
joint state shares). The object polyline comes from the right arm's pose through FK.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..core.band.gli import gli
from ..core.band.scene import SceneGeometry, compatibility_events, hand_distance, rod_polyline
from ..core.robot.joints import LEFT_ARM, RIGHT_ARM
from ..core.robot.kinematics import BaxterKinematics
from . import bagio
from .bagio import BAND_TOPIC


#: the largest gap between a band polygon's stamp and its joint state's: half a 100 Hz
#: joint-state period, so a polygon is paired with the sample it lies nearest
STAMP_TOLERANCE_NS = 5_000_000


def nearest_rows(joint_stamps_ns: np.ndarray, stamps_ns: np.ndarray,
                 tolerance_ns: int = STAMP_TOLERANCE_NS) -> np.ndarray:
    """For each of ``stamps_ns`` (M,) the row of the joint state with the nearest stamp, or
    -1 where none lies within ``tolerance_ns``; ties go to the earlier joint state."""
    joint_stamps_ns = np.asarray(joint_stamps_ns, dtype=np.int64)
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    order = np.argsort(joint_stamps_ns, kind='stable')
    sorted_ns = joint_stamps_ns[order]
    if not len(sorted_ns):
        return np.full(len(stamps_ns), -1)
    right = np.clip(np.searchsorted(sorted_ns, stamps_ns), 0, len(sorted_ns) - 1)
    left = np.clip(right - 1, 0, len(sorted_ns) - 1)
    pick = np.where(np.abs(stamps_ns - sorted_ns[left]) <= np.abs(sorted_ns[right] - stamps_ns),
                    left, right)
    rows = order[pick]
    return np.where(np.abs(sorted_ns[pick] - stamps_ns) <= tolerance_ns, rows, -1)


@dataclass
class BandSeries:
    """Per band sample: stamp, time from the first sample, GLI, hand distance, events."""

    stamp_ns: np.ndarray          # (M,)
    t_s: np.ndarray               # (M,)
    gli: np.ndarray               # (M,)
    hand_distance_m: np.ndarray   # (M,)
    joint_rows: np.ndarray        # (M,) row of the paired sample in ``joints``
    joints: bagio.JointStateSeries
    events: list                  # (sample, event)
    bands: list                   # (M,) arrays (n_k, 3)
    unpaired: int = 0             # polygons left out: no joint state near their stamp


def read_band_series(path: str | os.PathLike, geom: SceneGeometry,
                     kin: BaxterKinematics | None = None,
                     skip_unpaired: bool = False,
                     joints: bagio.JointStateSeries | None = None,
                     topic: str = BAND_TOPIC) -> BandSeries:
    """GLI and hand distance of every band polygon in the bag at ``path`` (on ``topic``: the
    world's band, or another source's such as the band estimator's).

    ``skip_unpaired`` leaves out polygons whose joint state is not in the bag (a live
    recording can start on a band message whose joint state came just before it subscribed).
    ``joints``: the bag's joint states (both arms, :data:`RIGHT_ARM` + :data:`LEFT_ARM`) if
    the caller has read them already (reading them is most of the time this takes).

    Raises
    ------
    BagError
        If the bag has no band polygons, or (unless skip_unpaired) one whose stamp matches
        no joint state.
    """
    kin = kin or BaxterKinematics()
    if joints is None:
        joints = bagio.read_joint_states(path, RIGHT_ARM + LEFT_ARM)
    all_stamps, all_bands = [], []
    for m in bagio.iter_messages(path, [topic]):
        all_stamps.append(m.msg.header.stamp.sec * 1_000_000_000 + m.msg.header.stamp.nanosec)
        all_bands.append(np.array([[p.x, p.y, p.z] for p in m.msg.polygon.points],
                                  dtype=float))
    paired = nearest_rows(joints.stamp_ns, np.array(all_stamps, dtype=np.int64))
    stamps, rows, bands = [], [], []
    unpaired = 0
    for stamp, row, band in zip(all_stamps, paired, all_bands):
        if row < 0:
            if skip_unpaired:
                unpaired += 1
                continue
            raise bagio.BagError(f'{path}: band polygon at {stamp} ns has no joint state '
                                 f'within {STAMP_TOLERANCE_NS / 1e6:g} ms of its stamp')
        stamps.append(stamp)
        rows.append(int(row))
        bands.append(band)
    if not bands:
        raise bagio.BagError(f'{path}: no {topic} messages')
    g, h, events = np.empty(len(bands)), np.empty(len(bands)), []
    for k, (band, row) in enumerate(zip(bands, rows)):
        q = joints.position[row]
        right_pose, left_pose = kin.gripper_poses(q[:7], q[7:])
        g[k] = gli(band, rod_polyline(right_pose, geom), closed_a=True)
        h[k] = hand_distance(right_pose, left_pose)
        events += [(k, e) for e in compatibility_events(band, right_pose, left_pose, geom)]
    stamp_ns = np.array(stamps, dtype=np.int64)
    return BandSeries(stamp_ns, (stamp_ns - stamp_ns[0]) * 1e-9, g, h, np.array(rows), joints,
                      events, bands, unpaired)
