"""Helpers of the recording tests: environments, private rclpy contexts, bag readers."""

import contextlib
import errno
import os
import struct
import subprocess
import sys
import threading
import time
from typing import Callable, Dict, Iterator, List, NamedTuple, Optional

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class BagMessage(NamedTuple):
    """One message read back from an MCAP file."""

    topic: str
    schema: Optional[Schema]
    channel: Channel
    data: bytes
    log_time_ns: int
    publish_time_ns: int


def child_env(**extra: str) -> Dict[str, str]:
    """Return the environment of a Python subprocess that imports the ROS wheels."""
    env = dict(os.environ)
    env.pop('_ROS_WHEELS_BOOTSTRAP_COMPLETE', None)
    env['PYTHONPATH'] = os.pathsep.join(
        [REPO] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONUNBUFFERED'] = '1'
    env.update(extra)
    return env


def wait_until(predicate: Callable[[], bool], *, timeout_s: float, what: str,
               period_s: float = 0.01, executor=None,
               check: Callable[[], None] | None = None) -> None:
    """
    Wait until ``predicate`` is true; fail the test after ``timeout_s`` seconds.

    The one wait of the tests: between two looks it spins ``executor`` once (for up to
    ``period_s``) or, without one, sleeps ``period_s``; ``check`` (if given) runs at every look
    and may fail the test early (e.g. a node process that exited).
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if check is not None:
            check()
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
        if executor is not None:
            executor.spin_once(timeout_sec=period_s)
        else:
            time.sleep(period_s)


def cdr_string(text: str) -> bytes:
    """Serialize a ``std_msgs/msg/String`` as little-endian CDR, without rclpy."""
    encoded = text.encode('utf-8') + b'\0'
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(encoded)) + encoded


def read_bag(mcap_path: str) -> List[BagMessage]:
    """Read every message of a finished MCAP file through its summary, in log time order."""
    with open(mcap_path, 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_summary() is not None, f'{mcap_path} has no summary'
        return [BagMessage(channel.topic, schema, channel, message.data, message.log_time,
                           message.publish_time)
                for schema, channel, message in reader.iter_messages()]


def read_truncated_bag(mcap_path: str) -> List[BagMessage]:
    """
    Read the messages of an MCAP file cut anywhere (a killed recording), in file order.

    Records are read sequentially until the first incomplete one.
    """
    schemas: Dict[int, Schema] = {}
    channels: Dict[int, Channel] = {}
    messages: List[BagMessage] = []
    with open(mcap_path, 'rb') as stream:
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    messages.append(BagMessage(
                        channel.topic, schemas.get(channel.schema_id), channel, record.data,
                        record.log_time, record.publish_time))
        except (McapError, EOFError, struct.error):
            pass
    return messages


@contextlib.contextmanager
def private_context() -> Iterator[object]:
    """Yield an initialized private ``rclpy.Context``; shut it down afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


class SpinningExecutor:
    """A single-threaded executor on a private context, spun by a background thread."""

    def __init__(self, context: object, nodes: List[object]) -> None:
        """Add ``nodes`` to a new executor on ``context`` and start spinning."""
        from rclpy.executors import SingleThreadedExecutor

        self._executor = SingleThreadedExecutor(context=context)
        for node in nodes:
            self._executor.add_node(node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.02)

    @property
    def spinning(self) -> bool:
        """Return True while the thread spins: no callback has raised."""
        return self._thread.is_alive() and not self._stop.is_set()

    def shutdown(self) -> None:
        """Stop spinning and shut the executor down."""
        self._stop.set()
        self._thread.join(timeout=10.0)
        self._executor.shutdown(timeout_sec=5.0)


@contextlib.contextmanager
def mounted_tmpfs(path: str, size_kib: int, *, read_only: bool = False) -> Iterator[bool]:
    """
    Mount a tmpfs of ``size_kib`` KiB on ``path``; yield whether that was possible.

    Mounting needs root (CAP_SYS_ADMIN) and a sandbox that allows it; callers fall back to
    injecting the error otherwise. The tmpfs is unmounted afterwards.
    """
    os.makedirs(path, exist_ok=True)
    options = f'size={size_kib}k,mode=0755' + (',ro' if read_only else '')
    try:
        mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', options, 'tmpfs', path],
                                 capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.SubprocessError):
        mounted = False
    try:
        yield mounted
    finally:
        if mounted and subprocess.run(['umount', path], capture_output=True,
                                      timeout=10).returncode != 0:
            subprocess.run(['umount', '-l', path], capture_output=True, timeout=10)


class FullDisk:
    """
    A replacement of ``os.write`` for files that may not grow beyond ``limit_bytes``.

    Writes past the limit are cut there (a partial write) and the next one fails with
    ``ENOSPC``, as on a full disk; truncating the file frees the room again.
    """

    def __init__(self, limit_bytes: int) -> None:
        """Let files grow to ``limit_bytes``."""
        self.limit_bytes = limit_bytes
        self.refused = 0

    def __call__(self, fd: int, data: bytes) -> int:
        """Write what fits; raise ``OSError(ENOSPC)`` when nothing does."""
        room = self.limit_bytes - os.lseek(fd, 0, os.SEEK_CUR)
        if room <= 0:
            self.refused += 1
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return os.write(fd, data[:room])


# Runs the recorder node with the MCAP file limited to argv[1] bytes (see FullDisk).
RECORDER_ON_FULL_DISK = """
import errno, os, sys
from fault_tolerant_planner.nodes import recorder_node
from fault_tolerant_planner.recording import bag_writer
limit = int(sys.argv.pop(1))
def write(fd, data):
    room = limit - os.lseek(fd, 0, os.SEEK_CUR)
    if room <= 0:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    return os.write(fd, data[:room])
bag_writer._os_write = write
recorder_node.main()
"""


def load_joint_state() -> object:
    """Return a 7-joint ``sensor_msgs/JointState``, as the load tests publish it."""
    from sensor_msgs.msg import JointState

    return JointState(name=[f'joint_{k}' for k in range(1, 8)], position=[0.1] * 7,
                      velocity=[0.0] * 7, effort=[0.0] * 7)


def load_sequence(data: bytes) -> int:
    """Return the sequence number a load message carries: its stamp, in ms."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)  # after the CDR encapsulation header
    return sec * 1000 + nanosec // 1_000_000


class PaceReport(NamedTuple):
    """How well ``publish_paced`` kept its rate."""

    messages: int  # per publisher
    elapsed_s: float
    rate_hz: float
    max_lag_s: float  # the latest a message went out behind its due time


def publish_paced(publishers: List[object], count: int, rate_hz: float) -> PaceReport:
    """
    Publish ``count`` messages on each publisher at ``rate_hz`` (absolute due times).

    Message ``n`` is stamped ``n`` ms, its sequence number (see ``load_sequence``); a late
    message is published at once, so the mean rate holds whatever the jitter.
    """
    message = load_joint_state()
    stamp = message.header.stamp
    start = time.perf_counter()
    max_lag_s = 0.0
    for sequence in range(count):
        lag_s = time.perf_counter() - (start + sequence / rate_hz)
        if lag_s < 0.0:
            time.sleep(-lag_s)
        else:
            max_lag_s = max(max_lag_s, lag_s)
        stamp.sec, milliseconds = divmod(sequence, 1000)
        stamp.nanosec = milliseconds * 1_000_000
        for publisher in publishers:
            publisher.publish(message)
    elapsed_s = time.perf_counter() - start
    return PaceReport(count, elapsed_s, (count - 1) / elapsed_s if count > 1 else 0.0,
                      max_lag_s)
