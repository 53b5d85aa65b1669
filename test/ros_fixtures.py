"""Helpers of the recording tests: environments, private rclpy contexts, bag readers."""

import contextlib
import os
import struct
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
               period_s: float = 0.01) -> None:
    """Poll ``predicate`` until it is true; fail the test after ``timeout_s`` seconds."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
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
    """Read the messages of an MCAP file cut anywhere (a killed recording), in file order.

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

    def shutdown(self) -> None:
        """Stop spinning and shut the executor down."""
        self._stop.set()
        self._thread.join(timeout=10.0)
        self._executor.shutdown(timeout_sec=5.0)
