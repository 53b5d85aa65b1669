"""
Write a rosbag2 (Jazzy, metadata version 9) bag folder holding one MCAP file.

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

The file is written without a user-space buffer, so the writer knows where its last whole
record ends. A failed write (``OSError``: ``ENOSPC`` on a full disk, an I/O error) stops the
writer for good, keeping every message of the chunks already written: the file is cut after
its last whole record and ended with a data-end record and a footer without summary section
(a complete MCAP that readers scan linearly) if there are 50 bytes of room, else left as that
readable prefix (as after a SIGKILL); ``metadata.yaml`` gets the final counts if there is room
(rewritten in place if need be). ``failure`` holds the error; later writes raise it.
"""

from collections.abc import Mapping, Sequence
import contextlib
from dataclasses import dataclass
import errno
import logging
import os
import threading
import time
from typing import Callable

from fault_tolerant_planner.core.errors import PlannerError
from fault_tolerant_planner.recording.message_definitions import (
    get_message_definition, MessageDefinition)
from fault_tolerant_planner.recording.rosbag2_yaml import (
    dump_yaml, INT64_MAX, is_int_in, OfferedQos, serialize_qos_profiles)
from mcap.data_stream import RecordBuilder
from mcap.records import DataEnd, Footer
from mcap.writer import __version__ as mcap_version
from mcap.writer import CompressionType, Writer

PROFILE = 'ros2'
LIBRARY = f'mcap-python {mcap_version}; fault_tolerant_planner recording'
METADATA_VERSION = 9
METADATA_FILE = 'metadata.yaml'
STORAGE_IDENTIFIER = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
MCAP_MAGIC = b'\x89MCAP0\r\n'

_COMPRESSIONS = {
    'none': CompressionType.NONE, 'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
}


_LOG = logging.getLogger(__name__)


class RecordingError(PlannerError, RuntimeError):
    """A bag cannot be created or written."""


def _reason(error: OSError) -> str:
    return error.strerror or str(error)


def _create_file(path: str, file_name: str) -> tuple[int, bool]:
    """
    Create the bag folder, or check that it is empty, and the MCAP file in it.

    :return: the file descriptor of the MCAP file, and whether the folder was created.
    """
    if os.path.exists(path) and not os.path.isdir(path):
        raise RecordingError(f'bag path {path} exists and is not a folder')
    try:
        created = not os.path.isdir(path)
        if not created and os.listdir(path):
            raise RecordingError(f'bag folder {path} already exists and is not empty')
        os.makedirs(path, exist_ok=True)
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC
        return os.open(os.path.join(path, file_name), flags, 0o666), created
    except OSError as error:
        raise RecordingError(f'cannot create bag folder {path}: {_reason(error)}') from None


# The system call behind every write to the MCAP file (a seam for fault-injection tests).
_os_write: Callable[[int, memoryview], int] = os.write


class _FileSink:
    """The MCAP file as mcap's ``Writer`` sees it: unbuffered, counting what the OS took."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.offset = 0  # bytes the OS has taken
        self.writes = 0  # write() calls completed, each one whole records

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            written = _os_write(self.fd, view)
            if written <= 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            self.offset += written
            view = view[written:]
        self.writes += 1
        return len(data)

    def tell(self) -> int:
        return self.offset

    def flush(self) -> None:
        """Nothing is buffered."""

    def cut(self, offset: int) -> None:
        """Drop everything after ``offset`` and write from there on."""
        os.ftruncate(self.fd, offset)
        os.lseek(self.fd, offset, os.SEEK_SET)
        self.offset = offset


@dataclass
class _Topic:
    name: str
    type_name: str
    channel_id: int
    offered_qos: list[OfferedQos]
    type_description_hash: str
    message_count: int = 0


class BagWriter:
    """
    Write messages, already CDR-serialized, to a rosbag2 MCAP bag folder.

    Use as a context manager or call ``finish()`` (idempotent). Methods are thread safe.
    Times are int nanoseconds since the Unix epoch. ``bag_path`` and ``mcap_path`` are the
    absolute paths of the folder and of the MCAP file.
    """

    def __init__(
        self,
        bag_path: str | os.PathLike,
        *,
        chunk_size_bytes: int = 256 * 1024,
        compression: str = 'none',
        flush_period_s: float = 0.5,
        background_flush: bool = True,
        ros_distro: str | None = None,
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        """
        Create the bag folder, the MCAP file and a first ``metadata.yaml``.

        :param bag_path: the bag folder; created, or else it must be empty.
        :param chunk_size_bytes: a chunk is closed once it holds about this many bytes.
        :param compression: chunk compression, ``none`` (rosbag2's default), ``zstd`` or ``lz4``.
        :param flush_period_s: wall time, s, after which an open chunk is written to the file
            and ``metadata.yaml`` refreshed.
        :param background_flush: flush from a daemon thread even when no message arrives;
            otherwise only ``write_message`` flushes.
        :param ros_distro: stored in the metadata; ``$ROS_DISTRO`` or ``jazzy`` if None.
        :param custom_data: string pairs stored as the metadata's ``custom_data``.
        :raises RecordingError: the folder cannot be created or is not empty, the first records
            cannot be written (nothing is left behind then), or an option is bad.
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
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._times = (INT64_MAX, 0)  # first and last log time, ns
        # The file up to its last whole record: its size, message counts and times.
        self._kept_offset = 0
        self._flushed: dict[str, int] = {}
        self._flushed_times = self._times
        self._reported: dict[str, int] | None = {}  # the counts of metadata.yaml
        self._finished = self._final_written = False
        self.last_error: BaseException | None = None  # met by the background flush
        self._failure: RecordingError | None = None
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None
        fd, created = _create_file(self.bag_path, self._file_name)
        self._sink = _FileSink(fd)
        try:
            self._writer = Writer(self._sink, chunk_size=int(chunk_size_bytes),
                                  compression=_COMPRESSIONS[compression])
            self._writer.start(profile=PROFILE, library=LIBRARY)
            self._write_metadata_record(final=False)
            self._writer.flush()
            self._write_metadata_file(final=False)
        except (OSError, RuntimeError) as error:
            os.close(fd)
            self._remove_files(created)
            reason = _reason(error) if isinstance(error, OSError) else str(error)
            raise RecordingError(f'cannot write bag in {self.bag_path}: {reason}') from None
        self._commit()
        self._last_flush = time.monotonic()
        if background_flush:
            self._thread = threading.Thread(
                target=self._flush_loop, name='bag_writer_flush', daemon=True)
            self._thread.start()

    @property
    def finished(self) -> bool:
        """Tell whether the bag is closed: ``finish()`` was called or a write failed."""
        return self._finished

    @property
    def failure(self) -> RecordingError | None:
        """Return the write error that stopped the recording for good, or None."""
        return self._failure

    def topic_message_counts(self) -> dict[str, int]:
        """Return how many messages were written on each topic (after a failure: kept)."""
        with self._lock:
            return {name: topic.message_count for name, topic in self._topics.items()}

    def add_topic(
        self,
        topic: str,
        type_name: str,
        *,
        offered_qos: Sequence[OfferedQos] = (),
        type_description_hash: str = '',
        message_definition: MessageDefinition | None = None,
    ) -> MessageDefinition:
        """
        Add a topic: an MCAP channel, and its type's schema if new.

        :param topic: the fully qualified topic name.
        :param type_name: the message type, ``pkg/msg/Type``.
        :param offered_qos: the QoS profiles offered by the topic's publishers.
        :param type_description_hash: the type hash, ``RIHS01_<hex>``, or empty.
        :param message_definition: the schema; looked up in the installed ``.msg`` files if None.
        :return: the schema used; its encoding is ``unknown`` when no definition was found.
        :raises RecordingError: the topic exists with another type, the writer is finished, or
            a write failed (the recording is then stopped).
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
            writes, profiles = self._sink.writes, list(offered_qos)
            try:
                schema_id = self._schema_ids.get(type_name)
                if schema_id is None:
                    schema_id = self._writer.register_schema(
                        name=type_name, encoding=definition.encoding,
                        data=definition.text.encode('utf-8'))
                    self._schema_ids[type_name] = schema_id
                channel_id = self._writer.register_channel(
                    topic=topic, message_encoding=SERIALIZATION_FORMAT, schema_id=schema_id,
                    metadata={'offered_qos_profiles': serialize_qos_profiles(profiles),
                              'topic_type_hash': type_description_hash})
            except OSError as error:
                raise self._stop(error, f'cannot add {topic} to') from None
            self._topics[topic] = _Topic(
                topic, type_name, channel_id, profiles, type_description_hash)
            if self._sink.writes != writes:
                self._commit()
            return definition

    def write_message(
        self, topic: str, data: bytes, *, log_time_ns: int, publish_time_ns: int | None = None,
    ) -> None:
        """
        Write one CDR-serialized message, stored untouched.

        :param topic: a topic added with ``add_topic``.
        :param data: the serialized message.
        :param log_time_ns: receive time, int ns since the epoch.
        :param publish_time_ns: send time, int ns since the epoch; ``log_time_ns`` if None.
        :raises RecordingError: unknown topic, bad time, finished writer, or a write failure (the
            recording is then stopped, see ``failure``).
        """
        publish_time_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        if not (type(log_time_ns) is int and type(publish_time_ns) is int  # the fast path
                and 0 <= log_time_ns <= INT64_MAX and 0 <= publish_time_ns <= INT64_MAX):
            for value in (log_time_ns, publish_time_ns):
                if not is_int_in(value, 0, INT64_MAX):
                    raise RecordingError(f'times must be int nanoseconds >= 0, got {value!r}')
        with self._lock:
            if self._finished:
                self._check_open()
            entry = self._topics.get(topic)
            if entry is None:
                raise RecordingError(f'topic {topic} was not added')
            writes = self._sink.writes
            try:
                self._writer.add_message(
                    channel_id=entry.channel_id, log_time=log_time_ns,
                    publish_time=publish_time_ns, data=data)
            except OSError as error:
                raise self._stop(error, f'cannot write a message on {topic} to') from None
            entry.message_count += 1
            first, last = self._times
            if log_time_ns < first or log_time_ns > last:
                self._times = (min(first, log_time_ns), max(last, log_time_ns))
            if self._sink.writes != writes:  # a chunk was closed: it is in the file
                self._commit()
            due = time.monotonic() - self._last_flush >= self._flush_period_s
        if due:
            self.flush()

    def flush(self) -> None:
        """
        Close the open chunk, write it to the file and refresh ``metadata.yaml``.

        A failure to refresh ``metadata.yaml`` only sets ``last_error`` (the previous file
        stays, the next flush tries again).

        :raises RecordingError: writing the chunk failed; the recording is then stopped.
        """
        with self._lock:
            if self._finished:
                return
            self._last_flush = time.monotonic()
            try:
                self._writer.flush()
            except OSError as error:
                raise self._stop(error, 'cannot flush') from None
            self._commit()
            changed = self._flushed != self._reported
            self._reported = self._flushed
        if changed:
            try:
                self._write_metadata_file(final=False)
            except RecordingError as error:
                self.last_error, self._reported = error, None

    def finish(self) -> None:
        """
        Write the last chunk, the summary, the footer and the final ``metadata.yaml``.

        Idempotent: later calls, and calls after a write failure, do nothing.

        :raises RecordingError: writing failed (the first call only); the file then ends after
            its last whole chunk, as after a failed ``write_message``.
        """
        with self._lock:
            if self._finished:
                return
            self._finished = True
        self._stop_event.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join()
        with self._lock:
            if self._failure is not None:  # met by the background flush meanwhile
                raise RecordingError(str(self._failure))
            try:
                self._writer.flush()
                self._commit()
                self._write_metadata_record(final=True)
                self._writer.finish()
                os.fsync(self._sink.fd)
            except OSError as error:
                raise self._stop(error, 'cannot finish') from None
            os.close(self._sink.fd)
        self._write_metadata_file(final=True)

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, exc_type, exc_value, traceback) -> None:
        self.finish()

    def _check_open(self) -> None:
        if self._failure is not None:
            raise RecordingError(str(self._failure))
        if self._finished:
            raise RecordingError(f'bag {self.bag_path} is already finished')

    def _commit(self) -> None:
        """Note that the file ends with whole records holding every message so far."""
        self._kept_offset = self._sink.offset
        self._flushed = {name: topic.message_count for name, topic in self._topics.items()}
        self._flushed_times = self._times

    def _stop(self, error: OSError, doing: str) -> RecordingError:
        """
        Stop for good after a failed write (lock held); return the error to raise.

        The file is cut after its last whole record and ended with a data-end record and a
        footer (50 bytes, no summary section); then the final ``metadata.yaml`` is written.
        What cannot be written for want of room is left as it was.
        """
        self._finished = True
        self._stop_event.set()
        for topic in self._topics.values():
            topic.message_count = self._flushed.get(topic.name, 0)
        self._times = self._flushed_times
        builder = RecordBuilder()
        DataEnd(data_section_crc=0).write(builder)
        Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
        ending = 'ends with a footer'
        try:
            self._sink.cut(self._kept_offset)
            self._sink.write(builder.end() + MCAP_MAGIC)
        except OSError:
            ending = 'ends after its last whole record, without footer'
            with contextlib.suppress(OSError):
                self._sink.cut(self._kept_offset)
        for close in (os.fsync, os.close):
            with contextlib.suppress(OSError):
                close(self._sink.fd)
        with contextlib.suppress(RecordingError):  # else the last one stays, counting less
            self._write_metadata_file(final=True)
        self._failure = RecordingError(
            f'{doing} {self.mcap_path}: {_reason(error)}; the bag keeps '
            f'{sum(self._flushed.values())} messages, the file {ending}')
        self.last_error = self._failure
        return self._failure

    def _remove_files(self, folder_created: bool) -> None:
        for name in (self._file_name, METADATA_FILE, METADATA_FILE + '.tmp'):
            with contextlib.suppress(OSError):
                os.remove(os.path.join(self.bag_path, name))
        if folder_created:
            with contextlib.suppress(OSError):
                os.rmdir(self.bag_path)

    def _flush_loop(self) -> None:
        while not self._stop_event.wait(self._flush_period_s / 2.0):
            if time.monotonic() - self._last_flush < self._flush_period_s:
                continue
            try:
                self.flush()
            except RecordingError as error:  # the recording stopped; ``failure`` holds it
                self.last_error = error
            except Exception as error:  # noqa: B902 (a bug must not end the periodic flushes)
                self.last_error = error
                _LOG.exception('background flush of %s failed; flushing goes on',
                               self.mcap_path)

    def _write_metadata_record(self, *, final: bool) -> None:
        # rosbag2's MCAPStorage::update_metadata, called at open and at close.
        serialized = dump_yaml(self._metadata(final))
        self._writer.add_metadata('rosbag2', {'serialized_metadata': serialized})

    def _metadata(self, final: bool) -> dict[str, object]:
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
        """Replace ``metadata.yaml``; with no room for a new file, rewrite it in place."""
        data = (dump_yaml({'rosbag2_bagfile_information': self._metadata(final)}) + '\n').encode()
        path = os.path.join(self.bag_path, METADATA_FILE)
        with self._metadata_lock:
            if self._final_written:
                return
            temporary = path + '.tmp'
            try:
                with open(temporary, 'wb') as stream:
                    stream.write(data)
                os.replace(temporary, path)
            except OSError as error:
                with contextlib.suppress(OSError):
                    os.remove(temporary)
                try:  # in the blocks the file already holds, so that it is never cut
                    if error.errno != errno.ENOSPC or len(data) > os.stat(path).st_blocks * 512:
                        raise error
                    with open(path, 'r+b') as stream:
                        stream.write(data)
                        stream.truncate()
                except OSError:
                    raise RecordingError(f'cannot write {path}: {_reason(error)}') from None
            self._final_written = final
