"""
Node ``recorder``: record every topic of the ROS graph to a rosbag2 MCAP bag folder.

The package's own topics (:data:`fault_tolerant_planner.topics.PACKAGE_TOPICS`, types and QoS
known) are subscribed from the start, under the node's namespace, as ``ros2 bag record
--topics`` does: a message whose publisher lives for one message (``ros2 topic pub --once``)
or that comes before discovery would see it is recorded too. Other topics are discovered every
``discovery_period_s`` and each new one (with at least one publisher) gets a raw subscription,
so the CDR bytes are stored untouched. For discovered topics, as rosbag2 does,
the subscription QoS is adapted to the publishers' offers (reliable if every publisher is,
transient_local if every publisher is) and the publishers' profiles are stored as the
channel's ``offered_qos_profiles``. ``/rosout``, ``/parameter_events`` and hidden topics are
skipped unless listed in ``topics``.

With ``poll_queues`` (default) the subscriptions are polled, not called back: they belong to
a callback group that never runs, and a timer takes their queued messages (up to
``SUBSCRIPTION_DEPTH`` each) every ``POLL_PERIOD_S`` (:mod:`queue_polling`, the package's one
use of a private rclpy path, with a version check). The executor wakes up 100 times a second
instead of once per message. Where polling is not supported, or with ``poll_queues`` false,
every message is an executor callback (public API). The log time is the middleware's
reception time (the receive time of this process in the callback mode).
The recorder's own publications (its ``diagnostics``) are not recorded.

Run: ``ros2 run fault_tolerant_planner recorder_node --ros-args -p output:=runs/b``. With
``output`` empty the bag folder is ``rosbag2_YYYY_MM_DD-HH_MM_SS`` in the working directory, as
``ros2 bag record`` names it. SIGINT and SIGTERM finish the bag cleanly: exit code 0. A bad
parameter, or an ``output`` folder that cannot be created or written (under a read-only folder,
in ``/proc``, on a full disk), stops the node at start with one line
``[recorder] cannot start: parameter output: ...`` and exit code 2.

A write failure while recording (``ENOSPC`` on a full disk, an I/O error) stops the
recording, not the node: the bag keeps every message of the chunks already written (see
``bag_writer``: at most ``chunk_flush_period_s`` is lost), the node logs one error
``recording stopped: <what> <file>: No space left on device; the bag keeps N messages, ...``,
publishes it once on ``diagnostics`` as an ERROR status named ``recorder``, drops its
subscriptions and sets ``failure``. ``main`` then finishes cleanly with exit code 74
(``EX_IOERR``).
"""

from collections.abc import Sequence
import datetime
import functools
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from fault_tolerant_planner import topics
from fault_tolerant_planner.core.errors import ConfigError
from fault_tolerant_planner.exit_codes import EXIT_OK, EXIT_RECORDING_FAILED
from fault_tolerant_planner.nodes.node_support import PackageNode, run_node
from fault_tolerant_planner.nodes.qos import PROFILES
from fault_tolerant_planner.nodes.queue_polling import PolledGroup, polling_supported, take_queued
from fault_tolerant_planner.recording.bag_writer import BagWriter, RecordingError
from fault_tolerant_planner.recording.message_definitions import ENCODING_UNKNOWN
from fault_tolerant_planner.recording.message_types import import_message_type
from fault_tolerant_planner.recording.rosbag2_yaml import INT64_MAX, OfferedQos
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import (
    InvalidParameterTypeException, InvalidParameterValueException, ParameterException)
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy)

NODE_NAME = 'recorder'
DEFAULT_SKIPPED_TOPICS = frozenset({'/rosout', '/parameter_events'})
SUBSCRIPTION_DEPTH = 1000
POLL_PERIOD_S = 0.01


class ParameterError(ConfigError):
    """A parameter of the recorder is malformed."""

    def __init__(self, name: str, reason: str) -> None:
        """Record the parameter ``name`` and why it is rejected."""
        super().__init__(f'parameter {name}', reason)
        self.parameter = name


def default_output_path(now: datetime.datetime | None = None) -> str:
    """Return ``rosbag2_YYYY_MM_DD-HH_MM_SS`` (local time, as ``ros2 bag record`` names it)."""
    now = now or datetime.datetime.now()
    return now.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


def _duration_ns(duration: object) -> int:
    nanoseconds = int(getattr(duration, 'nanoseconds', 0))
    return min(max(nanoseconds, 0), INT64_MAX)


def offered_qos_from_profile(profile: QoSProfile) -> OfferedQos:
    """Convert an rclpy QoS profile (as a publisher offers it) to an ``OfferedQos``."""
    return OfferedQos(
        history=HistoryPolicy(int(profile.history)).name.lower(),
        depth=max(int(profile.depth), 0),
        reliability=ReliabilityPolicy(int(profile.reliability)).name.lower(),
        durability=DurabilityPolicy(int(profile.durability)).name.lower(),
        deadline_ns=_duration_ns(profile.deadline),
        lifespan_ns=_duration_ns(profile.lifespan),
        liveliness=LivelinessPolicy(int(profile.liveliness)).name.lower(),
        liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def adapted_qos(offered: Sequence[QoSProfile]) -> QoSProfile:
    """
    Return a subscription QoS compatible with every offer, as rosbag2 adapts it.

    Reliable if every publisher offers reliable, else best effort; transient_local if every
    publisher offers it, else volatile.
    """
    reliable = bool(offered) and all(
        int(p.reliability) == ReliabilityPolicy.RELIABLE for p in offered)
    transient = bool(offered) and all(
        int(p.durability) == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=SUBSCRIPTION_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


def is_hidden_topic(topic: str) -> bool:
    """Tell whether a name component starts with ``_`` (rclpy's hidden-topic rule)."""
    return any(token.startswith('_') for token in topic.split('/'))


class RecorderNode(PackageNode):
    """
    Record the topics of the graph into a rosbag2 MCAP bag folder.

    Parameters (read at start): ``output``, ``topics``, ``discovery_period_s``,
    ``chunk_flush_period_s``. Call ``stop()`` (or ``destroy_node()``) to finish the bag.
    After a write failure the node records nothing more and ``failure`` holds the error.
    """

    def __init__(
        self,
        *,
        context: Context | None = None,
        parameter_overrides: list[Parameter] | None = None,
        **node_options: Any,
    ) -> None:
        """
        Declare the parameters, create the bag, subscribe and start discovery.

        :param context: the rclpy context; the default context if None.
        :param parameter_overrides: values of the parameters, e.g. ``Parameter('output', ...)``.
        :param node_options: further keyword options of ``rclpy.node.Node``.
        :raises ParameterError: a parameter is malformed or the bag cannot be created.
        """
        self._writer: BagWriter | None = None
        self._discovery_timer = self._poll_timer = None
        super().__init__(NODE_NAME, context=context, parameter_overrides=parameter_overrides,
                         **node_options)
        self._subscribed: dict[str, object] = {}
        self._warned: set[str] = set()
        self._write_errors = 0
        self._failure: RecordingError | None = None
        self._polled = PolledGroup()
        try:
            (output, topic_list, discovery_period_s, flush_period_s,
             self._poll) = self._read_parameters()
            self._explicit_topics = self._resolve_topics(topic_list)
            try:
                self._writer = BagWriter(output, flush_period_s=flush_period_s)
            except RecordingError as error:
                raise ParameterError('output', str(error)) from None
        except ParameterError:
            super().destroy_node()
            raise
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                                  PROFILES[topics.DIAGNOSTICS])
        self.get_logger().info(f'recording to bag folder {self._writer.bag_path}')
        self._discovery_timer = self.create_timer(discovery_period_s, self.discover_topics)
        self._poll_timer = self.create_timer(POLL_PERIOD_S, self.poll)
        self._subscribe_package_topics()
        self.discover_topics()

    @property
    def bag_path(self) -> str:
        """Return the absolute path of the bag folder."""
        return self._writer.bag_path

    @property
    def recorded_topics(self) -> list[str]:
        """Return the topics subscribed so far."""
        return sorted(self._subscribed)

    @property
    def failure(self) -> RecordingError | None:
        """Return the write error that stopped the recording, or None."""
        return self._failure

    def _read_parameters(self) -> tuple[str, list[str], float, float, bool]:
        period_range = FloatingPointRange(from_value=0.05, to_value=10.0, step=0.0)
        declarations = [
            ('output', '', ParameterDescriptor(
                description='Bag folder to create (absent or empty); empty means '
                            'rosbag2_YYYY_MM_DD-HH_MM_SS in the working directory.',
                read_only=True)),
            ('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
                description='Topics to record; empty or unset means every topic except '
                            '/rosout, /parameter_events and hidden ones.', read_only=True)),
            ('discovery_period_s', 0.2, ParameterDescriptor(
                description='Period of topic discovery, s.', read_only=True,
                floating_point_range=[period_range])),
            ('chunk_flush_period_s', 0.5, ParameterDescriptor(
                description='Longest wall time an MCAP chunk stays open before it is '
                            'written to the file, s.', read_only=True,
                floating_point_range=[period_range])),
            ('poll_queues', True, ParameterDescriptor(
                description='Take queued messages every 10 ms (fast) instead of one executor '
                            'callback per message', read_only=True)),
        ]
        values = []
        for name, default, descriptor in declarations:
            try:
                parameter = self.declare_parameter(name, default, descriptor)
                value = parameter.value
            except (InvalidParameterTypeException, InvalidParameterValueException,
                    ParameterException) as error:
                raise ParameterError(name, str(error).splitlines()[0]) from None
            values.append(value)
        output, topics, discovery_period_s, flush_period_s, poll = values
        return (output or default_output_path(), list(topics or []),
                float(discovery_period_s), float(flush_period_s), bool(poll))

    def _resolve_topics(self, topics: list[str]) -> set[str]:
        resolved = set()
        for index, name in enumerate(topics):
            if not name.strip():
                raise ParameterError('topics', f'entry {index} is an empty topic name')
            try:
                resolved.add(self.resolve_topic_name(name.strip()))
            except Exception as error:  # noqa: B902 (rclpy raises several name errors)
                raise ParameterError('topics', f'entry {index} {name!r}: {error}') from None
        return resolved

    def _wanted(self, topic: str) -> bool:
        if self._explicit_topics:
            return topic in self._explicit_topics
        return topic not in DEFAULT_SKIPPED_TOPICS and not is_hidden_topic(topic)

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def discover_topics(self) -> None:
        """Subscribe to every wanted topic that has a publisher and is not recorded yet."""
        if self._writer is None or self._writer.finished:
            if self._writer is not None and self._writer.failure is not None:
                self._stop_recording(self._writer.failure)  # met by the background flush
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscribed or not self._wanted(topic):
                continue
            if len(types) != 1:
                self._warn_once(f'types:{topic}',
                                f'topic {topic} has several types {types}; recording {types[0]}')
            try:
                self._subscribe(topic, types[0])
            except Exception as error:  # noqa: B902 (one bad topic must not stop the rest)
                if self._writer.failure is not None:
                    self._stop_recording(self._writer.failure)
                    return
                self._warn_once(f'subscribe:{topic}', f'cannot record {topic}: {error}')

    def _subscribe_package_topics(self) -> None:
        """Subscribe to the package's own topics now, with their known types and QoS."""
        for package_topic in topics.PACKAGE_TOPICS:
            topic = self.resolve_topic_name(package_topic.name)
            if not self._wanted(topic):
                continue
            profile = PROFILES[package_topic]
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SUBSCRIPTION_DEPTH,
                             reliability=profile.reliability, durability=profile.durability)
            self._add_subscription(topic, package_topic.type, qos, [profile], '')

    def _add_subscription(self, topic: str, type_name: str, qos: QoSProfile,
                          offers: list[QoSProfile], type_hash: str) -> None:
        message_type = import_message_type(type_name)
        definition = self._writer.add_topic(
            topic, type_name, offered_qos=[offered_qos_from_profile(p) for p in offers],
            type_description_hash=type_hash)
        if definition.encoding == ENCODING_UNKNOWN:
            self._warn_once(f'definition:{topic}',
                            f'no message definition for {type_name}: {definition.error}')
        subscription = self.create_subscription(
            message_type, topic, functools.partial(self._on_message, topic), qos, raw=True,
            callback_group=self._polled if self._poll else None)
        if self._poll and not polling_supported(subscription):
            self.destroy_subscription(subscription)
            self._poll = False
            self._warn_once('poll', 'queue polling is not supported by this rclpy: one '
                                    'executor callback per message')
            subscription = self.create_subscription(
                message_type, topic, functools.partial(self._on_message, topic), qos, raw=True)
        self._subscribed[topic] = subscription
        self.get_logger().info(
            f'recording {topic} [{type_name}] ({qos.reliability.name.lower()}, '
            f'{qos.durability.name.lower()})')

    def _subscribe(self, topic: str, type_name: str) -> None:
        # The recorder's own publications (its diagnostics) are not recorded.
        me = (self.get_name(), self.get_namespace())
        infos = [info for info in self.get_publishers_info_by_topic(topic)
                 if info.topic_type == type_name and (info.node_name, info.node_namespace) != me]
        if not infos:
            return
        profiles = [info.qos_profile for info in infos]
        qos = adapted_qos(profiles)
        for policy, wanted in (('reliability', ReliabilityPolicy.RELIABLE),
                               ('durability', DurabilityPolicy.TRANSIENT_LOCAL)):
            offers = {int(getattr(profile, policy)) == wanted for profile in profiles}
            if len(offers) > 1:
                self._warn_once(f'{policy}:{topic}',
                                f'publishers of {topic} mix {policy} offers; using '
                                f'{getattr(qos, policy).name.lower()}')
        hashes = [str(info.topic_type_hash) for info in infos]
        type_hash = next((h for h in hashes if h.startswith('RIHS')), '')
        self._add_subscription(topic, type_name, qos, profiles, type_hash)

    def poll(self) -> None:
        """Record the messages queued on every polled subscription (run by a timer)."""
        if not self._poll:
            return
        for topic, subscription in list(self._subscribed.items()):
            for data, info in take_queued(subscription, SUBSCRIPTION_DEPTH):
                if not self._record(topic, data, info):
                    return

    def _on_message(self, topic: str, data: bytes) -> None:
        """Record one message delivered by the executor (the callback mode)."""
        self._record(topic, data, None)

    def _record(self, topic: str, data: bytes, info: object) -> bool:
        """Write one message; return False once the recording has stopped."""
        log_time_ns = _stamp(info, 'received_timestamp') or time.time_ns()
        publish_time_ns = _stamp(info, 'source_timestamp') or log_time_ns
        try:
            self._writer.write_message(topic, data, log_time_ns=log_time_ns,
                                       publish_time_ns=publish_time_ns)
        except Exception as error:  # noqa: B902 (a bad message never stops the recorder)
            if self._writer.failure is not None:
                self._stop_recording(self._writer.failure)
                return False
            self._write_errors += 1
            if self._write_errors == 1 or self._write_errors % 1000 == 0:
                self.get_logger().error(
                    f'cannot record a message on {topic} ({self._write_errors} so far): {error}')
        return True

    def _stop_recording(self, failure: RecordingError) -> None:
        """After a write failure: log and report it once, and drop every subscription."""
        if self._failure is not None:
            return
        self._failure = failure
        self.stop_future.set_result(failure)   # ends the process's spin: exit code 74
        for timer in (self._discovery_timer, self._poll_timer):
            timer.cancel()
        for subscription in self._subscribed.values():
            self.destroy_subscription(subscription)
        text = f'recording stopped: {failure}'
        if not self.context.ok():
            print(f'{NODE_NAME}: {text}', file=sys.stderr, flush=True)
            return
        self.get_logger().error(text)
        kept = sum(self.topic_message_counts().values())
        array = DiagnosticArray(status=[DiagnosticStatus(
            level=DiagnosticStatus.ERROR, name=NODE_NAME, message=text, hardware_id=self.bag_path,
            values=[KeyValue(key='bag', value=self.bag_path),
                    KeyValue(key='messages_kept', value=str(kept))])])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)

    def wait_for_diagnostics(self, timeout_s: float) -> bool:
        """Wait until the diagnostics published so far are acknowledged, or ``timeout_s``."""
        return self._diagnostics.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))

    def stop(self) -> None:
        """Stop discovery and finish the bag; idempotent."""
        writer = self._writer
        if writer is None or writer.finished:
            return
        self.poll()  # what is queued still goes in
        for timer in (self._discovery_timer, self._poll_timer):
            timer.cancel()
        if writer.finished:  # the last poll met a write failure
            return
        try:
            writer.finish()
        except RecordingError as error:
            if writer.failure is not None:
                self._stop_recording(writer.failure)
            else:
                print(f'{NODE_NAME}: {error}', file=sys.stderr, flush=True)
            return
        counts = self.topic_message_counts()
        self._log_info(f'bag {writer.bag_path} finished: {sum(counts.values())} messages on '
                       f'{len(counts)} topics')

    def topic_message_counts(self) -> dict[str, int]:
        """Return how many messages were recorded on each topic so far."""
        return self._writer.topic_message_counts() if self._writer is not None else {}

    def _log_info(self, text: str) -> None:
        # After shutdown (SIGINT, SIGTERM) /rosout is gone: print instead of logging.
        if self.context.ok():
            self.get_logger().info(text)
        else:
            print(f'{NODE_NAME}: {text}', flush=True)

    def exit_code(self) -> int:
        """74 after a write failure, else 0."""
        return EXIT_RECORDING_FAILED if self._failure is not None else EXIT_OK

    def finish(self) -> None:
        """Finish the bag and, after a failure, let its ERROR status reach the subscribers."""
        self.stop()
        if self._failure is not None and self.context.ok():
            self.wait_for_diagnostics(1.0)
        super().finish()

    def destroy_node(self) -> None:
        """Finish the bag, then destroy the node."""
        self.stop()
        super().destroy_node()


def _stamp(info: object, key: str) -> int | None:
    """Return a time of rmw's message info, int ns since the epoch, if it has a valid one."""
    value = info.get(key) if isinstance(info, dict) else None
    return value if isinstance(value, int) and 0 < value <= INT64_MAX else None


def main(args: list[str] | None = None) -> int:
    """
    Run the recorder until SIGINT or SIGTERM (exit code 0).

    Exit code 2 on a bad parameter or an unusable ``output``, 74 after a write failure.
    """
    return run_node(RecorderNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
