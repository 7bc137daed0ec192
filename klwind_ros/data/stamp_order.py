"""Messages written to a bag in stamp order (no ROS): the recorder's ``log_time: header``.

Messages arrive per topic in batches, so their stamps interleave out of order across topics.
They are kept until they are ``reorder_window_ns`` older (in stamp time) than the newest one,
then written in (stamp, topic order, arrival) order; a chunk is closed at every multiple of
``flush_period_ns`` of stamp time, so the same messages give the same bytes whatever the
batching, and a recording killed with SIGKILL keeps all but its last period.
"""
from __future__ import annotations


class StampOrderWriter:
    """The buffer between a recorder's subscriptions and its bag (see the module docstring).

    ``bag`` needs ``write_raw(topic, log_time_ns, data)`` and ``flush()``.
    """

    def __init__(self, reorder_window_ns: int, flush_period_ns: int) -> None:
        if flush_period_ns <= 0 or reorder_window_ns < 0:
            raise ValueError('flush period must be > 0 and reorder window >= 0')
        self.reorder_window_ns = int(reorder_window_ns)
        self.flush_period_ns = int(flush_period_ns)
        self._pending: list[tuple[int, int, int, str, bytes]] = []  # stamp, topic, seq, ...
        self._seq = 0
        self._next_flush_ns: int | None = None

    def __len__(self) -> int:
        return len(self._pending)

    def add(self, stamp_ns: int, topic_order: int, topic: str, data: bytes) -> None:
        self._pending.append((int(stamp_ns), topic_order, self._seq, topic, data))
        self._seq += 1

    def write_ready(self, bag, everything: bool = False) -> int:
        """Write what is older than the window (or ``everything``); returns how many."""
        if not self._pending:
            return 0
        self._pending.sort()
        limit = self._pending[-1][0] - self.reorder_window_ns
        period = self.flush_period_ns
        n = len(self._pending) if everything else sum(1 for p in self._pending if p[0] <= limit)
        for log_ns, _, _, topic, data in self._pending[:n]:
            if self._next_flush_ns is None:
                self._next_flush_ns = (log_ns // period + 1) * period
            elif log_ns >= self._next_flush_ns:
                bag.flush()
                self._next_flush_ns = (log_ns // period + 1) * period
            bag.write_raw(topic, log_ns, data)
        del self._pending[:n]
        return n
