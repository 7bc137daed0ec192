"""Baxter joint names and the conversion of joint-state samples to arm vectors.

The real robot publishes ``/robot/joint_states`` with 17 names in alphabetical order and the
gripper joints as separate one-name messages on the same topic, so everything here merges by
name and never assumes a fixed index.
"""
from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

ARM_SUFFIXES = ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')
RIGHT_ARM = tuple('right_' + s for s in ARM_SUFFIXES)
LEFT_ARM = tuple('left_' + s for s in ARM_SUFFIXES)
#: The 17 names of the real robot's main joint-state message, in its (alphabetical) order.
BAXTER_JOINT_STATE_NAMES = tuple(sorted(
    ('head_nod', 'head_pan', 'torso_t0') + LEFT_ARM + RIGHT_ARM))
RIGHT_GRIPPER = ('r_gripper_l_finger_joint',)
LEFT_GRIPPER = ('l_gripper_l_finger_joint',)
#: Neutral pose of either arm (s0 s1 e0 e1 w0 w1 w2), rad.
NEUTRAL_ARM = (0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0)


def arm_names(side: str) -> tuple[str, ...]:
    """Joint names of one arm (``'right'`` or ``'left'``) in s0 s1 e0 e1 w0 w1 w2 order."""
    if side == 'right':
        return RIGHT_ARM
    if side == 'left':
        return LEFT_ARM
    raise ValueError(f"arm side must be 'right' or 'left', got {side!r}")


class JointStateMerger:
    """Latest value of every joint seen, merged across messages by name.

    The real Baxter splits its joint states across messages (the grippers come alone), so a
    consumer keeps one merged view and asks it for the vectors it needs.
    """

    def __init__(self) -> None:
        self.position: dict[str, float] = {}
        self.velocity: dict[str, float] = {}

    def update(self, names: Sequence[str], position: Sequence[float],
               velocity: Sequence[float] = ()) -> tuple[str, ...]:
        """Merge one message; velocities are optional, as in sensor_msgs/JointState.

        Returns the names whose positions it updated (none for a message without
        positions). A joint updated without a velocity loses its old one, so that
        :meth:`velocities` never pairs a new position with a stale velocity.

        Raises
        ------
        ValueError
            For a name listed twice, or positions or velocities (when given) of another
            length than the names; nothing is merged then.
        """
        names = list(names)
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f'joint state names {", ".join(twice)} more than once')
        if len(position) and len(position) != len(names):
            raise ValueError(f'joint state has {len(names)} names but {len(position)} positions')
        if len(velocity) and len(velocity) != len(names):
            raise ValueError(f'joint state has {len(names)} names but {len(velocity)} '
                             'velocities')
        for i, name in enumerate(names):
            if len(position):
                self.position[name] = float(position[i])
            if len(velocity):
                self.velocity[name] = float(velocity[i])
            elif len(position):
                self.velocity.pop(name, None)
        return tuple(names) if len(position) else ()

    def has(self, wanted: Iterable[str]) -> bool:
        """Whether every one of ``wanted`` has a position."""
        return all(w in self.position for w in wanted)

    def positions(self, wanted: Sequence[str]) -> np.ndarray:
        """Positions of ``wanted``, shape (len(wanted),); KeyError names any missing."""
        missing = [w for w in wanted if w not in self.position]
        if missing:
            raise KeyError(f'no position received yet for {", ".join(missing)}')
        return np.array([self.position[w] for w in wanted])

    def velocities(self, wanted: Sequence[str]) -> np.ndarray | None:
        """Velocities of ``wanted`` or None if any of them never came with one."""
        if not all(w in self.velocity for w in wanted):
            return None
        return np.array([self.velocity[w] for w in wanted])
