"""rosbag2 (MCAP) input and output without ROS: bag -> arrays, arrays -> bag, recovery.

Readers use rosbags; recovery of a bag whose recorder was killed uses mcap's stream reader, which
yields every record of the complete chunks of a file that has no summary or footer.
"""
from __future__ import annotations

import functools
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
from rosbags.rosbag2 import CompressionFormat, CompressionMode, Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg

from .. import topics

#: names as stored in bags (resolved, no namespace)
JOINT_STATES_TOPIC = topics.JOINT_STATES
BAND_TOPIC = topics.absolute(topics.BAND)
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
COMPRESSIONS = ('none', 'zstd')
MCAP_MAGIC = b'\x89MCAP0\r\n'



class BagError(ValueError):
    """A bag that cannot be used, with a message that names the file and the problem."""


@functools.lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy message definitions known to rosbags."""
    return get_typestore(Stores.ROS2_JAZZY)


def mcap_files(path: str | os.PathLike) -> list[Path]:
    """The .mcap files of a bag given as a directory or as one .mcap file."""
    path = Path(path)
    if path.is_file():
        return [path]
    return sorted(path.glob('*.mcap'))


def _open_reader(path: Path) -> Reader:
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    if path.is_dir() and not (path / 'metadata.yaml').exists():
        hint = ' (killed recording? run: bag_tool recover ' + str(path) + ')' \
            if mcap_files(path) else ''
        raise BagError(f'{path}: not a rosbag2 bag, no metadata.yaml{hint}')
    if path.is_file() and path.suffix != '.mcap':
        raise BagError(f'{path}: not a bag (expected a bag directory or a .mcap file)')
    reader = Reader(path)
    try:
        reader.open()
    except Exception as exc:  # rosbags raises several types for damaged files
        hint = ('; if its recorder was killed, `bag_tool recover` may save it'
                if 'magic' in str(exc).lower() or 'footer' in str(exc).lower()
                or 'metadata' in str(exc).lower() else '')
        raise BagError(f'{path}: cannot read bag: {exc}{hint}') from None
    return reader


@dataclass
class BagMessage:
    """One deserialized message with its log time (ns since the epoch)."""

    topic: str
    msgtype: str
    log_time_ns: int
    msg: object
    raw: bytes = b''


def iter_messages(path: str | os.PathLike, topics: Sequence[str] | None = None
                  ) -> Iterator[BagMessage]:
    """Deserialized messages of a bag in log-time order, optionally only some topics."""
    path = Path(path)
    reader = _open_reader(path)
    store = typestore()
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        if not conns:
            return  # rosbags reads every connection when given none
        for conn in conns:
            _register(store, conn.msgtype, conn.msgdef.data)
        try:
            for conn, t_ns, raw in reader.messages(connections=conns):
                yield BagMessage(conn.topic, conn.msgtype, t_ns,
                                 store.deserialize_cdr(raw, conn.msgtype), bytes(raw))
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f'{path}: damaged bag: {exc}') from None
    finally:
        reader.close()


def _register(store, msgtype: str, msgdef: str) -> None:
    if msgtype not in store.types and msgdef:
        store.register(get_types_from_msg(msgdef, msgtype))


@dataclass
class JointStateSeries:
    """Joint states of a bag as arrays, merged by name.

    Attributes
    ----------
    names : the joints asked for, in that order.
    log_time_ns : ndarray (N,), receive time of each sample.
    stamp_ns : ndarray (N,), header stamp of each sample.
    position : ndarray (N, J), rad.
    velocity : ndarray (N, J) or None where the messages carry none.
    """

    names: tuple[str, ...]
    log_time_ns: np.ndarray
    stamp_ns: np.ndarray
    position: np.ndarray
    velocity: np.ndarray | None
    messages_read: int = 0
    skipped: int = field(default=0)


def read_joint_states(path: str | os.PathLike, joints: Sequence[str],
                      topic: str = JOINT_STATES_TOPIC) -> JointStateSeries:
    """Samples of ``joints`` from every message on ``topic`` that has all of them.

    Messages that carry other joints only (the real robot's one-name gripper messages) are
    skipped and counted in ``skipped``.

    Raises
    ------
    BagError
        If the bag has no such topic, or no message has all of ``joints``.
    """
    path = Path(path)
    joints = tuple(joints)
    t_log, t_stamp, pos, vel = [], [], [], []
    velocity_complete = True
    read = skipped = 0
    widest: list[str] = []
    for bm in iter_messages(path, [topic]):
        read += 1
        msg = bm.msg
        index = {n: i for i, n in enumerate(msg.name)}
        if not all(j in index for j in joints):
            skipped += 1
            if len(msg.name) > len(widest):
                widest = list(msg.name)
            continue
        idx = [index[j] for j in joints]
        position = np.asarray(msg.position, dtype=float)
        if position.shape[0] != len(msg.name):
            raise BagError(f'{path}: joint state with {len(msg.name)} names '
                           f'and {position.shape[0]} positions')
        pos.append(position[idx])
        velocity = np.asarray(msg.velocity, dtype=float)
        if velocity.shape[0] == len(msg.name):
            vel.append(velocity[idx])
        else:
            velocity_complete = False
        t_log.append(bm.log_time_ns)
        t_stamp.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    if read == 0:
        raise BagError(f'{path}: no {topic} messages')
    if not pos:
        missing = [j for j in joints if j not in widest]
        raise BagError(f'{path}: no {topic} message has all of the joints asked for; '
                       f'missing {", ".join(missing)}')
    return JointStateSeries(
        names=joints, log_time_ns=np.array(t_log, dtype=np.int64),
        stamp_ns=np.array(t_stamp, dtype=np.int64), position=np.array(pos),
        velocity=np.array(vel) if velocity_complete else None,
        messages_read=read, skipped=skipped)


def header_stamp_ns(data: bytes | memoryview) -> int | None:
    """The header stamp (ns) of a serialized message that starts with std_msgs/Header, read
    from its CDR bytes without deserializing (None if the encoding is not little-endian CDR).
    """
    if len(data) < 12 or data[0] != 0 or data[1] not in (1, 3):
        return None
    sec = int.from_bytes(data[4:8], 'little', signed=True)
    nanosec = int.from_bytes(data[8:12], 'little')
    return sec * 1_000_000_000 + nanosec


def joint_state_message(names: Sequence[str], position: Sequence[float],
                        velocity: Sequence[float] = (), effort: Sequence[float] = (),
                        stamp_ns: int = 0):
    """A rosbags JointState message (for writing bags without ROS)."""
    store = typestore()
    Header = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    JointState = store.types[JOINT_STATE_TYPE]
    return JointState(
        header=Header(stamp=Time(sec=int(stamp_ns // 1_000_000_000),
                                 nanosec=int(stamp_ns % 1_000_000_000)), frame_id=''),
        name=list(names), position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64))


#: band polygon vertices are published on this grid (m): finer than any contact measurement,
#: and float32 coordinates on it compress well in recordings
VERTEX_QUANTUM_M = 2.0 ** -13


def polygon_stamped_cdr(points: np.ndarray, stamp_ns: int, frame_id: str) -> bytes:
    """A geometry_msgs/PolygonStamped, serialized (CDR) by rosbags, whose padding bytes are
    zero: the same polygon always gives the same bytes (rclpy leaves padding undefined)."""
    store = typestore()
    types = store.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 1_000_000_000),
                                                   nanosec=int(stamp_ns % 1_000_000_000)),
        frame_id=frame_id)
    point = types['geometry_msgs/msg/Point32']
    polygon = types['geometry_msgs/msg/Polygon'](
        points=[point(x=float(x), y=float(y), z=float(z)) for x, y, z in points])
    msg = types['geometry_msgs/msg/PolygonStamped'](header=header, polygon=polygon)
    return bytes(store.serialize_cdr(msg, 'geometry_msgs/msg/PolygonStamped'))


class BagWriter:
    """A rosbag2 MCAP bag being written, that refuses to overwrite and can flush its data.

    Parameters
    ----------
    path : bag directory to create; it must not exist.
    """

    def __init__(self, path: str | os.PathLike, compression: str = 'none') -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path}: exists already, not overwriting it')
        if compression not in COMPRESSIONS:
            raise BagError(f'compression must be one of {COMPRESSIONS}, got {compression!r}')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == 'zstd':
            # MCAP chunk compression: what `ros2 bag record --compression-format zstd
            # --compression-mode message` is not, and what readers decompress transparently
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    def add_topic(self, topic: str, msgtype: str, msgdef: str | None = None) -> None:
        """Declare a topic; its type must be known to rosbags' Jazzy store or given."""
        store = typestore()
        if msgtype not in store.types:
            if not msgdef:
                raise BagError(f'{topic}: message type {msgtype} is unknown to rosbags')
            _register(store, msgtype, msgdef)
        self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=store)
        self.counts[topic] = 0

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def write_raw(self, topic: str, log_time_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized (CDR) message."""
        self._writer.write(self._connections[topic], log_time_ns, data)
        self.counts[topic] += 1

    def write(self, topic: str, log_time_ns: int, msg) -> None:
        """Append one rosbags message object."""
        conn = self._connections[topic]
        self.write_raw(topic, log_time_ns, typestore().serialize_cdr(msg, conn.msgtype))

    def flush(self) -> None:
        """Close the pending chunk and push it to the file.

        What has been flushed survives a SIGKILL of the process (see :func:`recover`). This
        reaches into rosbags' MCAP writer, whose chunks otherwise close only at 1 MiB; the
        version range of rosbags is pinned for it and the kill test would catch a change.
        """
        storage = getattr(self._writer, 'storage', None)
        chunk = getattr(storage, 'chunk', None)
        if chunk is not None and chunk.bio.tell() and hasattr(storage, 'close_chunk'):
            storage.close_chunk()
        bio = getattr(storage, 'bio', None)
        if bio is not None:
            bio.flush()
            os.fsync(bio.fileno())

    def close(self) -> None:
        """Write the index, the footer and metadata.yaml."""
        self._writer.close()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_joint_states(path: str | os.PathLike, t_ns: np.ndarray, names: Sequence[str],
                       position: np.ndarray, velocity: np.ndarray | None = None,
                       topic: str = JOINT_STATES_TOPIC) -> Path:
    """Write a bag of joint states from arrays: ``t_ns`` (N,), ``position`` (N, J).

    The bag is assembled in a temporary directory next to ``path`` and renamed into place,
    so a failure leaves nothing behind.
    """
    path = Path(path)
    if path.exists():
        raise BagError(f'{path}: exists already, not overwriting it')
    position = np.asarray(position, dtype=float)
    if position.ndim != 2 or position.shape[1] != len(names) or len(t_ns) != len(position):
        raise ValueError(f'position must be (len(t_ns), {len(names)}), got {position.shape}')
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix='.' + path.name + '.', dir=path.parent))
    try:
        inner = tmp / path.name
        with BagWriter(inner) as bag:
            bag.add_topic(topic, JOINT_STATE_TYPE)
            for i, t in enumerate(t_ns):
                v = velocity[i] if velocity is not None else ()
                bag.write(topic, int(t), joint_state_message(names, position[i], v,
                                                             stamp_ns=int(t)))
        os.rename(inner, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


@dataclass
class RecoveryReport:
    """What :func:`recover` found: messages per topic and whether the file ended cleanly."""

    source: Path
    output: Path
    counts: dict[str, int]
    truncated: bool
    error: str = ''


def recover(src: str | os.PathLike, dst: str | os.PathLike | None = None) -> RecoveryReport:
    """Turn the MCAP of a killed recording into a valid bag, keeping every complete chunk.

    Parameters
    ----------
    src : bag directory (with or without metadata.yaml) or a .mcap file.
    dst : bag directory to write; default ``<src>_recovered``. It must not exist.
        The source is never modified.
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    src = Path(src)
    files = mcap_files(src) if src.exists() else []
    if not files:
        raise BagError(f'{src}: no .mcap file to recover')
    for mcap_path in files:
        with open(mcap_path, 'rb') as stream:
            if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                raise BagError(f'{mcap_path}: not an MCAP file (no MCAP magic at its start): '
                               'nothing to recover')
    dst = Path(dst) if dst else src.parent / (src.name.removesuffix('.mcap') + '_recovered')
    if dst.exists():
        raise BagError(f'{dst}: exists already, not overwriting it')
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    truncated, error = False, ''
    tmp = Path(tempfile.mkdtemp(prefix='.' + dst.name + '.', dir=dst.parent))
    try:
        inner = tmp / dst.name
        with BagWriter(inner) as bag:
            for mcap_path in files:
                with open(mcap_path, 'rb') as stream:
                    try:
                        for record in StreamReader(stream, skip_magic=False).records:
                            if isinstance(record, Schema):
                                schemas[record.id] = record
                            elif isinstance(record, Channel):
                                channels[record.id] = record
                            elif isinstance(record, Message):
                                ch = channels[record.channel_id]
                                if not bag.has_topic(ch.topic):
                                    sc = schemas[ch.schema_id]
                                    bag.add_topic(ch.topic, sc.name, sc.data.decode())
                                bag.write_raw(ch.topic, record.log_time, record.data)
                    except Exception as exc:  # the torn tail of a killed recording
                        truncated, error = True, f'{type(exc).__name__}: {exc}'
            counts = dict(bag.counts)
        if not sum(counts.values()):
            raise BagError(f'{src}: no complete chunk to recover ({error or "no messages"}); '
                           'nothing written')
        os.rename(inner, dst)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return RecoveryReport(src, dst, counts, truncated, error)


def summarize(path: str | os.PathLike) -> dict:
    """Topics, message counts, duration and rates of a bag, as a plain dict."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        duration_s = max(reader.duration, 0) / 1e9
        topics = {}
        for conn in reader.connections:
            n = conn.msgcount
            topics[conn.topic] = {
                'type': conn.msgtype, 'count': n,
                'rate_hz': (n - 1) / duration_s if duration_s > 0 and n > 1 else 0.0}
        return {'path': str(path), 'duration_s': duration_s,
                'messages': reader.message_count, 'topics': topics}
    finally:
        reader.close()
