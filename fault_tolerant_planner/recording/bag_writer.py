"""Write a rosbag2 (Jazzy, metadata version 9) bag folder holding one MCAP file.

The layout is that of rosbag2's ``rosbag2_storage_mcap`` plugin and ``SequentialWriter``:
``<folder>/<folder name>_0.mcap`` (profile ``ros2``; one ``ros2msg`` schema per type, named
``pkg/msg/Type``; one ``cdr`` channel per topic whose metadata holds ``offered_qos_profiles``
and ``topic_type_hash``; log time = receive time; a ``rosbag2`` metadata record written at
open and at close) and ``<folder>/metadata.yaml`` (``rosbag2_bagfile_information``).

Unlike rosbag2, which writes ``metadata.yaml`` only at close, this writer writes it at start
and refreshes it after each periodic flush, so that a recording killed by SIGKILL still has
one; until ``finish()`` it counts only the messages already flushed to the file. A chunk is
closed when it holds ``chunk_size_bytes`` and at least every ``flush_period_s`` of wall time,
which bounds what a killed recording loses.
"""

from dataclasses import dataclass
import os
import threading
import time
from typing import BinaryIO, Dict, List, Mapping, Optional, Sequence, Union

from mcap.writer import __version__ as mcap_version
from mcap.writer import CompressionType, Writer
import yaml

from fault_tolerant_planner.recording.message_definitions import (
    get_message_definition, MessageDefinition)

PROFILE = 'ros2'
LIBRARY = f'mcap-python {mcap_version}; fault_tolerant_planner recording'
METADATA_VERSION = 9
METADATA_FILE = 'metadata.yaml'
STORAGE_IDENTIFIER = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
INT64_MAX = 2 ** 63 - 1
NS_PER_S = 1_000_000_000
# rmw's RMW_DURATION_INFINITE, as publishers of most middlewares report it.
DURATION_INFINITE_NS = INT64_MAX

_COMPRESSIONS = {
    'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
}
_ANY = ('system_default', 'best_available', 'unknown')
_POLICIES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('reliable', 'best_effort') + _ANY,
    'durability': ('transient_local', 'volatile') + _ANY,
    'liveliness': ('automatic', 'manual_by_topic') + _ANY,
}


class RecordingError(RuntimeError):
    """A bag cannot be created or written."""


@dataclass(frozen=True)
class OfferedQos:
    """A publisher's offered QoS profile; policies are rmw's strings, durations int ns."""

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = 'system_default'
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self) -> None:
        """Reject unknown policy strings and durations that are not int ns >= 0."""
        for policy, allowed in _POLICIES.items():
            if getattr(self, policy) not in allowed:
                raise ValueError(f'{policy} {getattr(self, policy)!r} not one of {allowed}')
        for name in ('depth', 'deadline_ns', 'lifespan_ns', 'liveliness_lease_duration_ns'):
            value = getattr(self, name)
            if not _is_int_in(value, 0, INT64_MAX):
                raise ValueError(f'{name} must be an int >= 0, got {value!r}')

    def to_yaml_dict(self) -> Dict[str, object]:
        """Return the profile as rosbag2 Jazzy encodes it (``rosbag2_storage/qos.cpp``)."""
        def rmw_time(duration_ns: int) -> Dict[str, int]:
            return {'sec': duration_ns // NS_PER_S, 'nsec': duration_ns % NS_PER_S}
        return {
            'history': self.history, 'depth': self.depth,
            'reliability': self.reliability, 'durability': self.durability,
            'deadline': rmw_time(self.deadline_ns), 'lifespan': rmw_time(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': rmw_time(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }


def _is_int_in(value: object, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


class _Rosbag2Dumper(yaml.SafeDumper):
    """Emit YAML shaped like yaml-cpp's: indented sequences, ``~``, ``""``, no aliases."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        return super().increase_indent(flow, False)

    def ignore_aliases(self, data: object) -> bool:
        return True


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.ScalarNode:
    if value == '':
        return dumper.represent_scalar('tag:yaml.org,2002:str', '', style='"')
    return dumper.represent_str(value)


_Rosbag2Dumper.add_representer(
    type(None), lambda dumper, _: dumper.represent_scalar('tag:yaml.org,2002:null', '~'))
_Rosbag2Dumper.add_representer(str, _represent_str)


def dump_yaml(data: object) -> str:
    """Dump ``data`` as block YAML in rosbag2's layout, without a trailing newline."""
    text = yaml.dump(data, Dumper=_Rosbag2Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=1 << 30)
    return text.rstrip('\n')


def serialize_qos_profiles(profiles: Sequence[OfferedQos]) -> str:
    """Serialize profiles as the ``offered_qos_profiles`` channel metadata string."""
    return dump_yaml([profile.to_yaml_dict() for profile in profiles])


def _create_file(path: str, file_name: str) -> BinaryIO:
    if os.path.exists(path) and not os.path.isdir(path):
        raise RecordingError(f'bag path {path} exists and is not a folder')
    try:
        if os.path.isdir(path) and os.listdir(path):
            raise RecordingError(f'bag folder {path} already exists and is not empty')
        os.makedirs(path, exist_ok=True)
        return open(os.path.join(path, file_name), 'xb')
    except OSError as error:
        reason = error.strerror or str(error)
        raise RecordingError(f'cannot create bag folder {path}: {reason}') from None


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    offered_qos: List[OfferedQos]
    type_description_hash: str
    message_count: int = 0


class BagWriter:
    """Write messages, already CDR-serialized, to a rosbag2 MCAP bag folder.

    Use as a context manager or call ``finish()`` (idempotent). Methods are thread safe.
    Times are int nanoseconds since the Unix epoch. ``bag_path`` and ``mcap_path`` are the
    absolute paths of the folder and of the MCAP file.
    """

    def __init__(
        self,
        bag_path: Union[str, os.PathLike],
        *,
        chunk_size_bytes: int = 256 * 1024,
        compression: str = 'none',
        flush_period_s: float = 0.5,
        background_flush: bool = True,
        ros_distro: Optional[str] = None,
        custom_data: Optional[Mapping[str, str]] = None,
    ) -> None:
        """Create the bag folder, the MCAP file and a first ``metadata.yaml``.

        Args:
            bag_path: the bag folder; created, or else it must be empty.
            chunk_size_bytes: a chunk is closed once it holds about this many bytes.
            compression: chunk compression, ``none`` (rosbag2's default), ``zstd`` or ``lz4``.
            flush_period_s: wall time, s, after which an open chunk is written to the file
                and ``metadata.yaml`` refreshed.
            background_flush: flush from a daemon thread even when no message arrives;
                otherwise only ``write_message`` flushes.
            ros_distro: stored in the metadata; ``$ROS_DISTRO`` or ``jazzy`` if None.
            custom_data: string pairs stored as the metadata's ``custom_data``.

        Raises:
            RecordingError: the folder cannot be created or is not empty, or an option is bad.

        """
        if compression not in _COMPRESSIONS:
            raise RecordingError(f'compression {compression!r} not one of {list(_COMPRESSIONS)}')
        if chunk_size_bytes <= 0 or not flush_period_s > 0:
            raise RecordingError('chunk_size_bytes and flush_period_s must be positive')
        self.bag_path = os.path.abspath(os.fspath(bag_path))
        self._file_name = (os.path.basename(self.bag_path.rstrip(os.sep)) or 'bag') + '_0.mcap'
        self.mcap_path = os.path.join(self.bag_path, self._file_name)
        self._flush_period_s = float(flush_period_s)
        self._ros_distro = ros_distro or os.environ.get('ROS_DISTRO') or 'jazzy'
        self._custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()} or None
        self._lock = threading.RLock()
        self._metadata_lock = threading.Lock()
        self._topics: Dict[str, _Topic] = {}
        self._schema_ids: Dict[str, int] = {}
        self._times = (INT64_MAX, 0)  # first and last log time, ns
        self._flushed: Dict[str, int] = {}  # message counts at the last flush
        self._flushed_times = self._times
        self._finished = self._final_written = False
        self.last_error: Optional[BaseException] = None  # met by the background flush
        self._stream = _create_file(self.bag_path, self._file_name)
        try:
            self._writer = Writer(self._stream, chunk_size=int(chunk_size_bytes),
                                  compression=_COMPRESSIONS[compression])
            self._writer.start(profile=PROFILE, library=LIBRARY)
            self._write_metadata_record(final=False)
            self._writer.flush()
            self._write_metadata_file(final=False)
        except (OSError, RuntimeError) as error:
            self._stream.close()
            raise RecordingError(f'cannot write bag in {self.bag_path}: {error}') from None
        self._last_flush = time.monotonic()
        self._stop_event = threading.Event()
        self._thread: Optional[threading.Thread] = None
        if background_flush:
            self._thread = threading.Thread(
                target=self._flush_loop, name='bag_writer_flush', daemon=True)
            self._thread.start()

    @property
    def finished(self) -> bool:
        """True once ``finish()`` has been called."""
        return self._finished

    def topic_message_counts(self) -> Dict[str, int]:
        """Return how many messages were written on each topic."""
        with self._lock:
            return {name: topic.message_count for name, topic in self._topics.items()}

    def add_topic(
        self,
        topic: str,
        type_name: str,
        *,
        offered_qos: Sequence[OfferedQos] = (),
        type_description_hash: str = '',
        message_definition: Optional[MessageDefinition] = None,
    ) -> MessageDefinition:
        """Add a topic: an MCAP channel, and its type's schema if new.

        Args:
            topic: the fully qualified topic name.
            type_name: the message type, ``pkg/msg/Type``.
            offered_qos: the QoS profiles offered by the topic's publishers.
            type_description_hash: the type hash, ``RIHS01_<hex>``, or empty.
            message_definition: the schema; looked up in the installed ``.msg`` files if None.

        Returns:
            The schema used; its encoding is ``unknown`` when no definition was found.

        Raises:
            RecordingError: the topic exists with another type, or the writer is finished.

        """
        definition = message_definition or get_message_definition(type_name)
        with self._lock:
            self._check_open()
            existing = self._topics.get(topic)
            if existing is not None:
                if existing.type_name != type_name:
                    raise RecordingError(
                        f'topic {topic} already recorded with type {existing.type_name}')
                return definition
            schema_id = self._schema_ids.get(type_name)
            if schema_id is None:
                schema_id = self._writer.register_schema(
                    name=type_name, encoding=definition.encoding,
                    data=definition.text.encode('utf-8'))
                self._schema_ids[type_name] = schema_id
            profiles = list(offered_qos)
            channel_id = self._writer.register_channel(
                topic=topic, message_encoding=SERIALIZATION_FORMAT, schema_id=schema_id,
                metadata={'offered_qos_profiles': serialize_qos_profiles(profiles),
                          'topic_type_hash': type_description_hash})
            self._topics[topic] = _Topic(
                topic, type_name, channel_id, profiles, type_description_hash)
            return definition

    def write_message(
        self, topic: str, data: bytes, *, log_time_ns: int, publish_time_ns: Optional[int] = None,
    ) -> None:
        """Write one CDR-serialized message, stored untouched.

        Args:
            topic: a topic added with ``add_topic``.
            data: the serialized message.
            log_time_ns: receive time, int ns since the epoch.
            publish_time_ns: send time, int ns since the epoch; ``log_time_ns`` if None.

        Raises:
            RecordingError: unknown topic, bad time, finished writer, or a write failure.

        """
        publish_time_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        for value in (log_time_ns, publish_time_ns):
            if not _is_int_in(value, 0, INT64_MAX):
                raise RecordingError(f'times must be int nanoseconds >= 0, got {value!r}')
        with self._lock:
            self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise RecordingError(f'topic {topic} was not added')
            try:
                self._writer.add_message(channel_id=entry.channel_id, log_time=log_time_ns,
                                         data=bytes(data), publish_time=publish_time_ns)
            except (OSError, ValueError) as error:
                raise RecordingError(f'cannot write message on {topic}: {error}') from None
            entry.message_count += 1
            self._times = (min(self._times[0], log_time_ns), max(self._times[1], log_time_ns))
            due = time.monotonic() - self._last_flush >= self._flush_period_s
        if due:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk, write it to the file and refresh ``metadata.yaml``.

        Raises:
            RecordingError: writing failed.

        """
        with self._lock:
            if self._finished:
                return
            self._last_flush = time.monotonic()
            try:
                self._writer.flush()
            except (OSError, ValueError) as error:
                raise RecordingError(f'cannot flush {self.mcap_path}: {error}') from None
            flushed = self.topic_message_counts()
            changed = flushed != self._flushed
            self._flushed, self._flushed_times = flushed, self._times
        if changed:
            self._write_metadata_file(final=False)

    def finish(self) -> None:
        """Write the last chunk, the summary, the footer and the final ``metadata.yaml``.

        Idempotent: later calls do nothing.

        Raises:
            RecordingError: writing failed (the first call only).

        """
        with self._lock:
            if self._finished:
                return
            self._finished = True
        self._stop_event.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        with self._lock:
            try:
                self._writer.flush()
                self._write_metadata_record(final=True)
                self._writer.finish()
                self._stream.flush()
                os.fsync(self._stream.fileno())
            except (OSError, ValueError) as error:
                raise RecordingError(f'cannot finish {self.mcap_path}: {error}') from None
            finally:
                self._stream.close()
        self._write_metadata_file(final=True)

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self.finish()

    def _check_open(self) -> None:
        if self._finished:
            raise RecordingError(f'bag {self.bag_path} is already finished')

    def _flush_loop(self) -> None:
        while not self._stop_event.wait(self._flush_period_s / 2.0):
            if time.monotonic() - self._last_flush < self._flush_period_s:
                continue
            try:
                self.flush()
            except Exception as error:  # noqa: B902 (keep flushing whatever happened)
                self.last_error = error

    def _write_metadata_record(self, *, final: bool) -> None:
        # rosbag2's MCAPStorage::update_metadata, called at open and at close.
        serialized = dump_yaml(self._metadata(final))
        self._writer.add_metadata('rosbag2', {'serialized_metadata': serialized})

    def _metadata(self, final: bool) -> Dict[str, object]:
        """Return the ``BagMetadata``; it counts only flushed messages unless ``final``."""
        with self._lock:
            counts = self.topic_message_counts() if final else dict(self._flushed)
            start_ns, end_ns = self._times if final else self._flushed_times
            topics = [{
                'topic_metadata': {
                    'name': topic.name, 'type': topic.type_name,
                    'serialization_format': SERIALIZATION_FORMAT,
                    'offered_qos_profiles': [q.to_yaml_dict() for q in topic.offered_qos],
                    'type_description_hash': topic.type_description_hash,
                },
                'message_count': counts.get(topic.name, 0),
            } for topic in self._topics.values()]
        total = sum(entry['message_count'] for entry in topics)
        duration = {'nanoseconds': end_ns - start_ns if total else 0}
        starting_time = {'nanoseconds_since_epoch': start_ns}
        # Key order of rosbag2's YAML::convert<BagMetadata>::encode; compression_* are empty
        # because MCAP chunk compression is a storage option, not rosbag2 compression.
        return {
            'version': METADATA_VERSION, 'storage_identifier': STORAGE_IDENTIFIER,
            'duration': duration, 'starting_time': starting_time, 'message_count': total,
            'topics_with_message_count': topics,
            'compression_format': '', 'compression_mode': '',
            'relative_file_paths': [self._file_name],
            'files': [{'path': self._file_name, 'starting_time': starting_time,
                       'duration': duration, 'message_count': total}],
            'custom_data': self._custom_data, 'ros_distro': self._ros_distro,
        }

    def _write_metadata_file(self, *, final: bool) -> None:
        text = dump_yaml({'rosbag2_bagfile_information': self._metadata(final)}) + '\n'
        path = os.path.join(self.bag_path, METADATA_FILE)
        with self._metadata_lock:
            if self._final_written:
                return
            self._final_written = final
            temporary = path + '.tmp'
            try:
                with open(temporary, 'w', encoding='utf-8') as stream:
                    stream.write(text)
                os.replace(temporary, path)
            except OSError as error:
                raise RecordingError(f'cannot write {path}: {error.strerror}') from None
