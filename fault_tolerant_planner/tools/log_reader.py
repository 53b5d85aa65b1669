"""
Read ROS 2 messages from an MCAP file, a rosbag2 folder or a demo's output folder.

:func:`read_messages` needs a finished file; :func:`read_raw_log` reads any MCAP file up to
where it was cut; :class:`DecodedLog` wraps messages decoded elsewhere in the same interface.
:func:`time_ns` is the one conversion of a ROS time (``sec``, ``nanosec``) to int ns.
"""

from collections.abc import Callable
from dataclasses import dataclass, field
import io
from pathlib import Path
import struct

from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.recording.message_types import import_message_type, message_type_name
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
from mcap.well_known import MessageEncoding
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message


@dataclass(frozen=True)
class LoggedMessage:
    """A decoded message with its log time (receive time, int ns)."""

    topic: str
    log_time_ns: int
    message: object


DEMO_BAG_FOLDER = 'bag'   # ``ftplanner demo --out DIR`` records into DIR/bag


def mcap_files(path: str | Path) -> list[Path]:
    """
    Return the .mcap files of a bag folder, or the file itself.

    A folder without .mcap files of its own is read through its ``bag/`` subfolder (the
    demo's output folder holds ``bag/`` and ``summary.json``), else through its only
    subfolder that holds .mcap files.

    :raises FileNotFoundError: no .mcap file there.
    """
    path = Path(path)
    if not path.is_dir():
        return [path]
    files = sorted(path.glob('*.mcap'))
    if files:
        return files
    inner = [path / DEMO_BAG_FOLDER] if (path / DEMO_BAG_FOLDER).is_dir() else []
    inner = inner or [d for d in sorted(path.iterdir()) if d.is_dir() and any(d.glob('*.mcap'))]
    files = sorted(inner[0].glob('*.mcap')) if len(inner) == 1 else []
    if not files:
        raise FileNotFoundError(f'{path}: no .mcap file in the folder (nor in a bag/ '
                                'subfolder)')
    return files


def read_messages(path: str | Path, topics: list[str] | None = None) -> list[LoggedMessage]:
    """Decode the messages of ``topics`` (all if None) in log-time order."""
    out = []
    for file in mcap_files(path):
        with open(file, 'rb') as stream:
            reader = make_reader(stream)
            types = {}
            for schema, channel, message in reader.iter_messages(topics=topics,
                                                                 log_time_order=True):
                if schema.name not in types:
                    types[schema.name] = import_message_type(schema.name)
                out.append(LoggedMessage(channel.topic, message.log_time,
                                         deserialize_message(message.data,
                                                             types[schema.name])))
    out.sort(key=lambda m: m.log_time_ns)
    return out


# --- Tolerant reading: any rosbag2-layout MCAP, complete or cut short ----------------------

MCAP_MAGIC = b'\x89MCAP0\r\n'
RECORD_HEAD = struct.Struct('<BQ')
KNOWN_OPCODES = frozenset(int(o) for o in Opcode)


class LogReadError(PlannerError, ValueError):
    """A log cannot be read at all (not an MCAP file, nothing readable); one-line message."""


@dataclass(frozen=True)
class RawMessage:
    """A message record still serialized: topic, log time (int ns) and CDR bytes."""

    topic: str
    log_time_ns: int
    data: bytes


@dataclass
class RawLog:
    """
    Every message of a log, undecoded, with the schemas and channels seen.

    :ivar files: the MCAP files read.
    :ivar topic_types: topic -> message type name (``pkg/msg/Type``).
    :ivar messages: the message records in log-time order.
    :ivar truncated: some file ended before its footer (a killed recording) or had a
        corrupt record; the records before that point were read.
    :ivar notes: one line per file that was cut, saying where.
    """

    files: list[Path]
    topic_types: dict[str, str]
    messages: list[RawMessage]
    truncated: bool
    notes: list[str]
    _schemas: dict[str, Schema] = field(default_factory=dict, repr=False)
    _decoders: dict[str, Callable[[bytes], object]] = field(default_factory=dict, repr=False)

    def topics_of_type(self, type_name: str) -> list[str]:
        """Return the topics whose message type is ``type_name``, sorted."""
        return sorted(t for t, name in self.topic_types.items() if name == type_name)

    def decode(self, topic: str) -> list[LoggedMessage]:
        """
        Decode the messages of ``topic`` (none if the topic is absent), log-time order.

        The installed message class is used when there is one, else a decoder built from the
        schema recorded in the file (``mcap_ros2``).

        :raises LogReadError: the type is neither installed nor described by a ros2msg schema.
        """
        if topic not in self.topic_types:
            return []
        decoder = self._decoders.get(topic)
        if decoder is None:
            decoder = self._decoders[topic] = self._decoder(topic)
        return [LoggedMessage(m.topic, m.log_time_ns, decoder(m.data))
                for m in self.messages if m.topic == topic]

    def _decoder(self, topic: str) -> Callable[[bytes], object]:
        type_name = self.topic_types[topic]
        try:
            message_type = import_message_type(type_name)
            return lambda data: deserialize_message(data, message_type)
        except ValueError:
            pass
        schema = self._schemas.get(topic)
        decoder = None
        if schema is not None:
            try:
                decoder = DecoderFactory().decoder_for(MessageEncoding.CDR, schema)
            except McapError:
                decoder = None
        if decoder is None:
            raise LogReadError(f'{topic}: type {type_name} is not installed and the log has '
                               'no ros2msg schema for it')
        return decoder


def read_raw_log(path: str | Path) -> RawLog:
    """
    Read every message record of an MCAP file or rosbag2 folder, tolerating a cut file.

    Records are read one by one from the start; a file that ends inside a record, or before
    its footer, is reported as truncated and what precedes is kept. ``metadata.yaml`` is not
    needed.

    :raises LogReadError: a file is not an MCAP file.
    :raises OSError: the path cannot be read.
    """
    log = RawLog(files=mcap_files(path), topic_types={}, messages=[], truncated=False,
                 notes=[])
    for file in log.files:
        _read_file(file, log)
    log.messages.sort(key=lambda m: m.log_time_ns)
    return log


def _read_file(file: Path, log: RawLog) -> None:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    size = file.stat().st_size
    with open(file, 'rb') as stream:
        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise LogReadError(f'{file} is not an MCAP file (no MCAP magic at its start)')
        while True:
            offset = stream.tell()
            record = _next_record(stream)
            if record is None:
                log.truncated = True
                log.notes.append(f'{file.name}: cut at byte {offset} of {size} '
                                 '(no footer); the records before were read')
                return
            opcode, body = record
            try:
                records = _parse(opcode, body)
            except (McapError, EOFError, struct.error, ValueError) as error:
                log.truncated = True
                log.notes.append(f'{file.name}: unreadable record at byte {offset} of {size} '
                                 f'({error}); the records before were read')
                return
            for item in records:
                _keep(item, schemas, channels, log)
            if opcode == Opcode.FOOTER:
                return


def _next_record(stream) -> tuple[int, bytes] | None:
    """Read the next record's opcode and whole bytes (head included); None at a cut or end."""
    head = stream.read(RECORD_HEAD.size)
    if len(head) < RECORD_HEAD.size:
        return None
    opcode, length = RECORD_HEAD.unpack(head)
    body = stream.read(length)
    if len(body) < length:
        return None
    return opcode, head + body


def _parse(opcode: int, record: bytes) -> list:
    """Return the records of one top-level record (a chunk's contents for a chunk)."""
    if opcode not in KNOWN_OPCODES:
        return []
    reader = StreamReader(io.BytesIO(record), skip_magic=True, emit_chunks=True)
    item = next(iter(reader.records))
    if isinstance(item, Chunk):
        return breakup_chunk(item, validate_crc=True)
    return [item]


def _keep(item, schemas: dict, channels: dict, log: RawLog) -> None:
    if isinstance(item, Schema):
        schemas[item.id] = item
    elif isinstance(item, Channel):
        channels[item.id] = item
        schema = schemas.get(item.schema_id)
        if schema is not None:
            log.topic_types.setdefault(item.topic, schema.name)
            log._schemas.setdefault(item.topic, schema)
    elif isinstance(item, Message) and item.channel_id in channels:
        channel = channels[item.channel_id]
        if channel.topic in log.topic_types:
            log.messages.append(RawMessage(channel.topic, item.log_time, item.data))


def time_ns(time: object) -> int:
    """Convert a ROS time (``builtin_interfaces/Time``: ``sec``, ``nanosec``) to int ns."""
    return int(time.sec) * 1_000_000_000 + int(time.nanosec)


def stamp_ns(msg: object) -> int:
    """Return the header stamp of a message as int ns."""
    return time_ns(msg.header.stamp)


@dataclass
class DecodedLog:
    """
    Messages already decoded (e.g. by :func:`read_messages`), with the interface of RawLog.

    The topic types are read from the message classes.
    """

    messages: list[LoggedMessage]
    files: list[Path] = field(default_factory=list)
    truncated: bool = False
    notes: list[str] = field(default_factory=list)
    topic_types: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Sort by log time and read the topic types."""
        self.messages = sorted(self.messages, key=lambda m: m.log_time_ns)
        for m in self.messages:
            self.topic_types.setdefault(m.topic, message_type_name(m.message))

    def topics_of_type(self, type_name: str) -> list[str]:
        """Return the topics whose message type is ``type_name``, sorted."""
        return sorted(t for t, name in self.topic_types.items() if name == type_name)

    def decode(self, topic: str) -> list[LoggedMessage]:
        """Return the messages of ``topic`` in log-time order (none if absent)."""
        return [m for m in self.messages if m.topic == topic]
