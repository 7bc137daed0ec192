"""The hand-distance shift: the demonstrated poses moved along the hand-distance direction, so
the planner can end between the hand distances the demonstrations wound at (issue 11).

Why: the KL policy with per-state costs is a softmax over the demonstrations' branches, and
the belief filter commits to one of them, so the final hand distance was a staircase on the
demonstrations' ends (docs/findings.md, "The hand-distance shift"). What the branches share is the winding;
what sets their hand distance is mostly where the object is held along the line between the
hands. So the planner keeps the latent policy for the winding (which branch, when) and moves
every state's joint positions by the joint change that translates the right gripper along the
hand axis, orientation kept, by the residual

    delta_t = clip(median(0, H_ref - b_t . m_t, H_ref - b_t . m_T), -max, max),
    m_t(k) = E[H(x_T) | x_t = k] under u,

from the hand distance the policy is expected to end at from the current belief b_t
(:meth:`KLPolicy.expected_terminal`) and the belief's hand distance now (m_T, the states' own):
the shift corrects where the branch ends, but never moves the commanded hand away from H_ref
(none while the branch is on the other side of H_ref from where it ends; the smaller of the
two corrections while both are on one side; the end's at the end, where the two agree).
Measured on the H_ref sweep (docs/findings.md): correcting the end alone, two windings at
0.31 m waited 3.5 s at 0.277 m (the branch ending at 0.321 m sits near 0.287 m until its
second turn); correcting the hand distance now alone sent 0.43 m to a lower branch. It is a
continuum of states
along the hand-distance direction, chosen each tick by the belief's own prediction; the
policy is not solved again. The command uses the shift of this tick; the filter compares
the measured pose with the shift of the command ``lag`` ticks before (the arm reaches a
command about ``lookahead`` ticks after it is given, by the command rule's design): with the
current shift instead, the first ticks' shift (2 to 5 cm at once) made the unmoved arm look
like states a branch further and the belief went there (one winding at H_ref 0.22 m ended at
0.240 instead of 0.221 m; docs/findings.md). With a ``gate`` the shift is scaled by the
belief's mass on the gate's states: in the physics world the band is wound by a plunge at
its own hand distance and the demonstrations move to theirs after it, so the shift waits for
the winding there (from the start it stopped the plunge from winding).
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from ..robot.joints import arm_names
from ..robot.kinematics import BaxterKinematics

#: damping of the gripper Jacobian's pseudo-inverse, m (about 1 cm: near a singular pose the
#: shift turns the joints less, it does not blow up)
DAMPING_M = 0.01


def hand_directions(kin: BaxterKinematics, right_q: np.ndarray, left_q) -> np.ndarray:
    """Joint change per metre of hand distance, (K, 7) rad/m, at each right-arm pose of
    ``right_q`` (K, 7) with the left arm at ``left_q`` (7,): the damped least-squares joint
    velocity that moves the right gripper frame along the unit vector from the left gripper
    to it, without turning it."""
    model = kin.model
    data = model.createData()
    right_id, left_id = model.getFrameId('right_gripper'), model.getFrameId('left_gripper')
    q_idx = [model.joints[model.getJointId(n)].idx_q for n in arm_names('right')]
    v_idx = [model.joints[model.getJointId(n)].idx_v for n in arm_names('right')]
    q = pin.neutral(model)
    q[[model.joints[model.getJointId(n)].idx_q for n in arm_names('left')]] = \
        np.asarray(left_q, dtype=float)
    right_q = np.asarray(right_q, dtype=float)
    out = np.empty_like(right_q)
    damping = DAMPING_M ** 2 * np.eye(6)
    for k, arm in enumerate(right_q):
        q[q_idx] = arm
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        axis = data.oMf[right_id].translation - data.oMf[left_id].translation
        axis /= np.linalg.norm(axis)
        jac = pin.getFrameJacobian(model, data, right_id, pin.LOCAL_WORLD_ALIGNED)[:, v_idx]
        out[k] = jac.T @ np.linalg.solve(jac @ jac.T + damping, np.r_[axis, 0.0, 0.0, 0.0])
    return out


class HandShift:
    """The shift of one solved policy: per tick, from the belief, the shift in metres for the
    command, and the earlier one the filter uses (a state's joint positions move by the
    shift times its row of ``directions``).

    Parameters
    ----------
    directions : (K, 7) joint change per metre of hand distance (:func:`hand_directions`).
    expected_end_m : (T + 1, K) the hand distance the policy ends at from each state (its
        last row: the states' own hand distance).
    hand_ref_m : the target hand distance, m.
    max_m : the largest shift either way, m.
    lag : control ticks between a command and the arm's arrival there (the filter's shift).
    gate : (K,) bool, optional: states where the shift applies; the shift is then scaled by
        the belief's mass on them (the physics settings: the states at the target's winding
        count, so the shift waits for the winding).

    Attributes
    ----------
    shift_m : the shift of the last command, m (0 before the first).
    """

    def __init__(self, directions: np.ndarray, expected_end_m: np.ndarray, hand_ref_m: float,
                 max_m: float, lag: int, gate: np.ndarray | None = None) -> None:
        self.directions = np.asarray(directions, dtype=float)
        self.expected_end_m = expected_end_m
        self.hand_ref_m = float(hand_ref_m)
        self.max_m = float(max_m)
        self.gate = None if gate is None else np.asarray(gate, dtype=bool)
        # the last ``lag`` commands' shifts; before the first ``lag`` commands, the arm's start
        self._given = deque([0.0], maxlen=max(int(lag), 1))
        self.shift_m = 0.0

    def filter_shift_m(self) -> float:
        """The shift the arm is taken to be at: that of the command ``lag`` commands ago (0
        before that many; with lag 0 or 1, the last command's)."""
        return self._given[0]

    def command_shift_m(self, belief: np.ndarray, t: int) -> float:
        """The shift for the command at time index ``t`` from the filtered belief (K,),
        remembered for the filter's later ticks."""
        t = min(max(int(t), 0), len(self.expected_end_m) - 1)
        to_end = self.hand_ref_m - float(belief @ self.expected_end_m[t])
        to_now = self.hand_ref_m - float(belief @ self.expected_end_m[-1])
        if not (np.isfinite(to_end) and np.isfinite(to_now)):
            shift = self._given[-1]
        else:
            # median(0, to_end, to_now): never away from H_ref (the module docstring)
            shift = 0.0 if to_end * to_now <= 0.0 else \
                math.copysign(min(abs(to_end), abs(to_now)), to_end)
            shift = float(np.clip(shift, -self.max_m, self.max_m))
            if self.gate is not None:        # finite: to_end is, so the belief is
                shift *= float(belief[self.gate].sum())
        self._given.append(shift)
        self.shift_m = shift
        return shift
