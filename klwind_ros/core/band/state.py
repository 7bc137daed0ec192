"""The state of the band at one instant: what every band world returns (:mod:`.world`).

Apart from the worlds' interface so that the worlds (:mod:`.winding`, :mod:`.physics`) import
it without importing :mod:`.world`, whose factory imports them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class BandState:
    """The band at one instant, in the robot base frame (m).

    band : (n, 3) closed polygon (the last vertex joins the first).
    rod : (m, 3) the object polyline, from the held end to the free end.
    gli : GLI of band and object (signed, normalised; hooked about 1, +1 a winding).
    hand_distance_m : distance of the gripper frame origins.
    events : compatibility events that began at this instant ('slack', 'contact_loss', ...).
    winding_turns : the kinematic world's winding progress (turns), None where not modelled.
    tension_n : band tension (N), None where not modelled.
    object_compression_m : the object's radial compression (m) where it has a soft section,
        else None.
    contact_polygon : (7, 3) the paper's contact polygon from simulated contacts, and
    contact_gli : its GLI with the object; None where not modelled or not in contact.
    """

    band: np.ndarray
    rod: np.ndarray
    gli: float
    hand_distance_m: float
    events: list[str] = field(default_factory=list)
    winding_turns: float | None = None
    tension_n: float | None = None
    object_compression_m: float | None = None
    contact_polygon: np.ndarray | None = None
    contact_gli: float | None = None
