"""Deliberately wrong implementations, swapped in when KLWIND_MUTANT names one.

test/test_mutants.py runs chosen tests with this folder first on PYTHONPATH, so every Python
process of the run (pytest and the nodes it starts) imports this file at start-up and applies
the mutant before any test code runs. Each mutant is a plausible mistake the suite must catch.
"""
import os

MUTANT = os.environ.get('KLWIND_MUTANT', '')


def _open_loop_replay():
    """The planner replaced by an open-loop replay of the nearest demonstration."""
    from klwind_ros.core.control import baselines, controller
    from klwind_ros.data.default_model import shipped_bags
    from klwind_ros.data.training_data import demo_tracks
    cache = {}

    def retarget(self, config):
        if 'tracks' not in cache:
            cache['tracks'] = demo_tracks(shipped_bags(), self.rate_hz, self.geom, self.kin)
        self.demos, self.closed_loop, self.gain = cache['tracks'], False, 1.0
        baselines.ReplayController.retarget(self, config)
    controller.Controller.retarget = retarget
    controller.Controller.tick = baselines.ReplayController.tick
    controller.Controller.t = baselines.ReplayController.t


def _no_gli_feedback():
    """The planner's belief filter without the measured GLI."""
    import dataclasses

    from klwind_ros.core.control import controller
    original = controller.Controller.retarget

    def retarget(self, config):
        original(self, dataclasses.replace(config, gli_feedback=False))
    controller.Controller.retarget = retarget


def _limiter_nan():
    """The command limiter passing non-finite targets on (as it once did)."""
    import numpy as np

    from klwind_ros.core.control import executor

    def call(self, target):
        step = self.limits.velocity * self.velocity_scale * self.dt_s
        cmd = self.limits.clip(np.clip(target, self.last - step, self.last + step))
        self.last = cmd
        return cmd
    executor.CommandLimiter.__call__ = call


def _hmm_dense():
    """EM that re-densifies the transition matrix (a small floor on every entry)."""
    import numpy as np
    import scipy.sparse as sp

    from klwind_ros.core.learning import hmm
    original = hmm.SparseGaussianHMM._mstep

    def mstep(self, stats):
        original(self, stats)
        dense = self.transmat_.toarray() + 1e-6
        self.transmat_ = sp.csr_matrix(dense / dense.sum(axis=1, keepdims=True))
        assert np.all(self.transmat_.data > 0)
    hmm.SparseGaussianHMM._mstep = mstep


def _recorder_drop():
    """The recorder losing one message in a hundred."""
    import sys

    from klwind_ros.data import bagio
    write, count = bagio.BagWriter.write_raw, [0]

    def write_raw(self, *args, **kwargs):
        # only the recorder's writes (the node runs as __main__, so patch where it writes)
        if sys._getframe(1).f_code.co_filename.endswith('recorder.py'):
            count[0] += 1
            if count[0] % 100 == 0:
                return None
        return write(self, *args, **kwargs)
    bagio.BagWriter.write_raw = write_raw


def _kl_no_log_guard():
    """The KL backward pass with plain desirabilities, log(P exp(-v)), no shift."""
    import numpy as np
    import scipy.sparse as sp

    from klwind_ros.core.control import kernels

    def backward(indptr, indices, data, log_p, q, g, horizon, settle, value):
        p = sp.csr_matrix((data, indices, indptr), shape=(len(q), len(q)))
        value[horizon] = g
        with np.errstate(divide='ignore', over='ignore'):
            for t in range(horizon - 1, -1, -1):
                cost = q + g if t >= horizon - settle else q
                value[t] = cost - np.log(p @ np.exp(-value[t + 1]))
    kernels.backward = backward


def _no_variance_floor():
    """The trainer skipping the variance floors."""
    from klwind_ros.core.learning import hmm
    from klwind_ros.data import training
    original = training.init_from_sequences

    def init(*args, **kwargs):
        kwargs['variance_floor'] = 0.0
        return original(*args, **kwargs)
    training.init_from_sequences = init
    hmm.SparseGaussianHMM.floor_covars = lambda self, covars: covars


def _limiter_no_restart():
    """The limiter that never starts again from the measured pose once it has a command:
    after a pause or a hand-moved arm it continues from its last command (as it once did)."""
    from klwind_ros.core.control import executor

    def follow(self, measured):
        if self.last is None:
            self.start(measured)
        return False
    executor.CommandLimiter.follow = follow
    executor.CommandLimiter.pause = lambda self: None


def _limiter_kept_across_retarget():
    """A re-solve whose new limiter starts from the old limiter's last command."""
    from klwind_ros.core.control import controller
    original = controller.Controller.retarget

    def retarget(self, config):
        old = getattr(self, 'limiter', None)
        original(self, config)
        if old is not None and old.last is not None:
            self.limiter.last = old.last.copy()
    controller.Controller.retarget = retarget


def _executor_value_early():
    """The command rule reading the cost-to-go one tick early (value[t] for value[t + 1])."""
    from klwind_ros.core.control import executor
    original = executor.LatentExecutor.command

    def command(self):
        value = self.policy.value
        shifted = type(self.policy)(self.policy.transmat, self.policy.log_p,
                                    self.policy.running_cost,
                                    value[[0] + list(range(len(value) - 1))],
                                    self.policy.terminal_cost, self.policy.settle)
        policy, self.policy = self.policy, shifted
        try:
            return original(self)
        finally:
            self.policy = policy
    executor.LatentExecutor.command = command


def _recorder_header_log_time():
    """The recorder in receive mode logging each message at its header stamp."""
    import sys

    from klwind_ros.data import bagio
    write = bagio.BagWriter.write_raw

    def write_raw(self, topic, log_time_ns, data, *args, **kwargs):
        if sys._getframe(1).f_code.co_filename.endswith('recorder.py'):
            log_time_ns = bagio.header_stamp_ns(data) or log_time_ns
        return write(self, topic, log_time_ns, data, *args, **kwargs)
    bagio.BagWriter.write_raw = write_raw


def _filter_without_joints():
    """The belief filter with the joints' likelihood taken out (a constant per state)."""
    import numpy as np

    from klwind_ros.core.control import executor
    original = executor.LatentExecutor.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        if self._diag_model is not None:
            mu, prec, const = self._diag_model
            self._diag_model = (mu, np.zeros_like(prec), np.zeros_like(const))
    executor.LatentExecutor.__init__ = init


def _no_hand_cost():
    """The re-solve with the hand-distance cost zeroed."""
    from klwind_ros.core.control import controller
    original = controller.quadratic_costs

    def costs(hand, gli, hand_ref, w_ref, weight_hand, *rest):
        return original(hand, gli, hand_ref, w_ref, 0.0, *rest)
    controller.quadratic_costs = costs


def _deactivate_keeps_commanding():
    """The planner's deactivate answering success while it goes on commanding (patched in
    rclpy's lifecycle mixin: the planner node runs as __main__, not as klwind_ros.planner)."""
    import lifecycle_msgs.msg
    from rclpy.lifecycle import node as lifecycle
    original = lifecycle.LifecycleNodeMixin.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        self._callbacks[lifecycle_msgs.msg.State.TRANSITION_STATE_DEACTIVATING] = \
            lambda previous: lifecycle.TransitionCallbackReturn.SUCCESS
    lifecycle.LifecycleNodeMixin.__init__ = init


def _overlap_culled_wrong():
    """The arm-overlap check's bounding-sphere culling turned round: MuJoCo asked only for
    the pairs that cannot touch, so the arms pass through each other unseen."""
    import mujoco
    import numpy as np

    from klwind_ros.core.band import physics

    def overlap(self):
        d = self.data
        apart = d.geom_xpos[self._overlap_a] - d.geom_xpos[self._overlap_b]
        far = np.einsum('ij,ij->i', apart, apart) > self._overlap_reach_sq
        return any(mujoco.mj_geomDistance(self.model, d, int(self._overlap_a[k]),
                                          int(self._overlap_b[k]), 0.01, None) < 0
                   for k in np.flatnonzero(far))
    physics.PhysicsWorld._arms_overlap = overlap


def _preflight_left_against_itself():
    """The preflight's left-arm row comparing the heard left arm with itself, not with
    left_hold: it always passes."""
    import dataclasses

    import numpy as np

    from klwind_ros.core.robot.joints import LEFT_ARM
    from klwind_ros.data import preflight
    original = preflight.run_checks

    def run_checks(heard, wanted):
        if all(n in heard.positions for n in LEFT_ARM):
            left = np.array([heard.positions[n] for n in LEFT_ARM])
            wanted = dataclasses.replace(wanted, left_hold=left)
        return original(heard, wanted)
    preflight.run_checks = run_checks


MUTANTS = {name[1:]: fn for name, fn in dict(globals()).items()
           if name.startswith('_') and callable(fn) and fn.__doc__}

if MUTANT:
    MUTANTS[MUTANT]()
