"""A bag's band polygons as a time series of GLI, hand distance and events (no ROS).

Each band polygon is paired with the joint state whose header stamp it carries (mock_baxter
stamps the band with the joint state it was computed from; on a real robot, with the
measurement time). The object polyline comes from the right arm's pose through FK.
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
    unpaired: int = 0             # polygons left out: no joint state with their stamp


def read_band_series(path: str | os.PathLike, geom: SceneGeometry,
                     kin: BaxterKinematics | None = None,
                     skip_unpaired: bool = False,
                     joints: bagio.JointStateSeries | None = None) -> BandSeries:
    """GLI and hand distance of every band polygon in the bag at ``path``.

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
    rows_by_stamp = {int(s): i for i, s in enumerate(joints.stamp_ns)}
    stamps, rows, bands = [], [], []
    unpaired = 0
    for m in bagio.iter_messages(path, [BAND_TOPIC]):
        stamp = m.msg.header.stamp.sec * 1_000_000_000 + m.msg.header.stamp.nanosec
        if stamp not in rows_by_stamp:
            if skip_unpaired:
                unpaired += 1
                continue
            raise bagio.BagError(f'{path}: band polygon at {stamp} ns has no joint state '
                                 'with that stamp')
        stamps.append(stamp)
        rows.append(rows_by_stamp[stamp])
        bands.append(np.array([[p.x, p.y, p.z] for p in m.msg.polygon.points], dtype=float))
    if not bands:
        raise bagio.BagError(f'{path}: no {BAND_TOPIC} messages')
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
