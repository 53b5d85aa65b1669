"""
What every node of the package shares: parameters, counted publishers, the main loop.

The main loop follows the Jazzy idiom (``rclpy.init`` installs rclpy's own SIGINT/SIGTERM
handling; a signal shuts the context down and the spin ends with ``ExternalShutdownException``)
with two additions:

- SIGINT and SIGTERM are blocked from the start of the executable (:mod:`fault_tolerant_
  planner.nodes.executables`) until the node and its executor exist, and again while the node
  is torn down. A signal that arrives while Python imports, while rclpy initialises or while
  the node is built waits and is handled at the first moment the node can spin.
- Python's own SIGINT handler (which rclpy's handler calls after it has shut the context
  down) only notes the signal instead of raising ``KeyboardInterrupt``. Raised from inside a
  call into rclpy's C++ layer (taking a message, converting it), a ``KeyboardInterrupt``
  surfaces as ``RuntimeError: Unable to convert call argument '0' to Python object`` and the
  node exits 1. The stop then comes only from rclpy's context shutdown, at a point where the
  executor can end cleanly, so a node stopped at any moment exits 0. Nothing is shut down from
  inside a Python signal handler, which can run in the middle of any rclpy call.
"""

from collections import Counter
from collections.abc import Callable
import json
import signal
import sys
import time

from fault_tolerant_planner.core.errors import ConfigError, PlannerError
from fault_tolerant_planner.exit_codes import EXIT_CONFIG, EXIT_OK
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.exceptions import (
    InvalidParameterTypeException, InvalidParameterValueException, ParameterException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.task import Future

LINGER_S = 0.1
"""How long a stopping node waits before it is destroyed, s (as ``ros2 topic pub``'s
``--keep-alive``): a reliable message published just before the stop still reaches its
subscribers."""

STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
"""The signals that stop a node (Ctrl-C, ``ros2 launch`` shutting down, ``kill``)."""


def block_stop_signals() -> None:
    """Hold SIGINT and SIGTERM pending in this thread (and in threads it starts)."""
    signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)


def unblock_stop_signals() -> None:
    """Deliver SIGINT and SIGTERM again (a pending one is handled at once)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


class StopSignals:
    """
    Python's handler of SIGINT and SIGTERM in a node: it notes the signal and returns.

    rclpy's own handler runs first and shuts the context down (the executor then ends with
    ``ExternalShutdownException``); this one only keeps Python from raising
    ``KeyboardInterrupt`` in the middle of an rclpy call, and tells :func:`run_node` that an
    error raised while the context was going down belongs to the stop.
    """

    def __init__(self) -> None:
        """Install the handler (before ``rclpy.init``, so rclpy's handler chains to it)."""
        self.received: list[int] = []
        for signum in STOP_SIGNALS:
            signal.signal(signum, self._note)

    def _note(self, signum, frame) -> None:
        self.received.append(signum)


class CountingPublisher:
    """
    A publisher that counts what it published (for the checks of a recording).

    With ``when_subscribed`` a message is published only while a subscription is matched
    (diagnostics: a volatile message sent before any reader matched is lost to everyone).
    """

    def __init__(self, publisher, counts: Counter, *, when_subscribed: bool = False) -> None:
        """Wrap ``publisher``; counts go to ``counts[publisher.topic_name]``."""
        self._publisher, self._counts = publisher, counts
        self._when_subscribed = when_subscribed

    def publish(self, msg) -> None:
        """
        Publish and count (or skip, when nobody listens and ``when_subscribed``).

        Nothing raises between the publish and the count (a stop signal raises nothing in a
        node: :class:`StopSignals`), so the counts written at exit hold every message sent.
        """
        if self._when_subscribed and self._publisher.get_subscription_count() == 0:
            return
        self._publisher.publish(msg)
        self._counts[self._publisher.topic_name] += 1

    def __getattr__(self, name):
        """Everything else is the wrapped publisher's."""
        return getattr(self._publisher, name)


class PackageNode(Node):
    """
    A node of this package: declared parameters, counted publishers, a clean exit.

    Parameter ``counts_file`` (default empty: none): a path where the node writes, when it
    exits, a JSON object ``{topic: messages published}`` (what a recording must hold).
    """

    def __init__(self, node_name: str, **node_options) -> None:
        """
        Create the node ``node_name`` and declare ``counts_file``.

        :param node_options: passed to :class:`rclpy.node.Node` (context, overrides, ...).
        """
        super().__init__(node_name, **node_options)
        self.publish_counts: Counter = Counter()
        self.stop_future = Future()
        """Done when the node wants its process to end (e.g. the recorder after a failure)."""
        self.counts_file = self.declare_checked(
            'counts_file', '', 'Write {topic: messages published} as JSON here at exit')

    def declare_checked(self, name: str, default, description: str, *,
                        floating_range: tuple[float, float] | None = None,
                        integer_range: tuple[int, int] | None = None,
                        read_only: bool = True):
        """
        Declare a parameter with a descriptor and return its value.

        :raises ConfigError: the value given at start is outside the range or of another type.
        """
        descriptor = ParameterDescriptor(description=description, read_only=read_only)
        if floating_range is not None:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(floating_range[0]), to_value=float(floating_range[1]))]
        if integer_range is not None:
            descriptor.integer_range = [IntegerRange(from_value=integer_range[0],
                                                     to_value=integer_range[1], step=1)]
        try:
            return self.declare_parameter(name, default, descriptor).value
        except InvalidParameterValueException:
            allowed = floating_range or integer_range
            raise ConfigError(f'parameter {name}', f'outside the allowed range {list(allowed)}'
                              if allowed else 'invalid value') from None
        except (InvalidParameterTypeException, ParameterException) as exc:
            raise ConfigError(f'parameter {name}', f'expected a value like {default!r} '
                              f'({type(default).__name__}): ' + _first_line(exc)) from None

    def counting_publisher(self, msg_type, topic: str, qos, *,
                           when_subscribed: bool = False) -> CountingPublisher:
        """``create_publisher`` whose messages are counted in :attr:`publish_counts`."""
        return CountingPublisher(self.create_publisher(msg_type, topic, qos),
                                 self.publish_counts, when_subscribed=when_subscribed)

    def exit_code(self) -> int:
        """Return the process's exit code once the node stops (0 unless a node says otherwise)."""
        return EXIT_OK

    def finish(self) -> None:
        """
        Do the last work before the node is destroyed.

        Give the middleware :data:`LINGER_S` to deliver what was published last (the context
        is already shut down, so acknowledgements cannot be awaited), then write
        :attr:`publish_counts` if asked.
        """
        if sum(self.publish_counts.values()):
            time.sleep(LINGER_S)
        if self.counts_file:
            with open(self.counts_file, 'w', encoding='utf-8') as stream:
                json.dump(dict(self.publish_counts), stream, sort_keys=True)
        self.get_logger().debug(f'published: {dict(self.publish_counts)}')


def _first_line(exc: Exception) -> str:
    return str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__


def run_node(factory: Callable[[], PackageNode], node_name: str,
             args: list[str] | None = None) -> int:
    """
    Run one node until SIGINT, SIGTERM or its :attr:`~PackageNode.stop_future`.

    :param factory: builds the node (after ``rclpy.init``).
    :param node_name: the node's name, for the start-up error line.
    :return: exit code: 0, :data:`EXIT_CONFIG` (2) when the node refuses to start (a bad
        parameter or file: one line ``[name] cannot start: ...`` on stderr), or the node's own
        :meth:`~PackageNode.exit_code`.
    """
    block_stop_signals()
    stop_signals = StopSignals()
    node = executor = None
    code = EXIT_OK
    try:
        rclpy.init(args=args)
        node = factory()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        unblock_stop_signals()   # a signal that came in the meantime is handled now
        executor.spin_until_future_complete(node.stop_future)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except PlannerError as exc:
        print(f'[{node_name}] cannot start: {exc}', file=sys.stderr, flush=True)
        code = EXIT_CONFIG
    except Exception as exc:  # noqa: B902 (rclpy raises RCLError when shut down mid-wait)
        # A signal shut the context down while the executor built its wait set or took a
        # message: a shutdown. (rclpy shuts the context down from a thread of its own, so
        # rclpy.ok() may still be true when the error reaches here.)
        if rclpy.ok() and not stop_signals.received:
            raise
        rclpy.logging.get_logger(node_name).debug(f'shutdown during a wait: {exc}')
    finally:
        block_stop_signals()
        if node is not None:
            node.finish()
            code = code or node.exit_code()
            node.destroy_node()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
    return code
