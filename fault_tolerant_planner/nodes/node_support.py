"""Parameter declaration and the Jazzy main loop shared by the nodes."""

from collections import Counter
from collections.abc import Callable
import json
import signal
import sys

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from fault_tolerant_planner.core.errors import ConfigError, PlannerError

EXIT_CONFIG = 2
PUBLISHED_PREFIX = 'published: '


class CountingPublisher:
    """A publisher that counts what it published (for the checks of a recording).

    With ``when_subscribed`` a message is published only while a subscription is matched
    (diagnostics: a volatile message sent before any reader matched is lost to everyone).
    """

    def __init__(self, publisher, counts: Counter, *, when_subscribed: bool = False) -> None:
        """Wrap ``publisher``; counts go to ``counts[publisher.topic_name]``."""
        self._publisher, self._counts = publisher, counts
        self._when_subscribed = when_subscribed

    def publish(self, msg) -> None:
        """Publish and count (or skip, when nobody listens and ``when_subscribed``)."""
        if self._when_subscribed and self._publisher.get_subscription_count() == 0:
            return
        self._publisher.publish(msg)
        self._counts[self._publisher.topic_name] += 1

    def __getattr__(self, name):
        """Everything else is the wrapped publisher's."""
        return getattr(self._publisher, name)


def counting_publisher(node: Node, msg_type, topic: str, qos, *,
                       when_subscribed: bool = False) -> CountingPublisher:
    """``node.create_publisher`` whose messages are counted in ``node.publish_counts``."""
    if not hasattr(node, 'publish_counts'):
        node.publish_counts = Counter()
    return CountingPublisher(node.create_publisher(msg_type, topic, qos), node.publish_counts,
                             when_subscribed=when_subscribed)


def _request_shutdown(signum: int, frame: object) -> None:
    """Shut rclpy down so that ``spin`` returns between callbacks, never inside one."""
    rclpy.try_shutdown()


def declare(node: Node, name: str, default, description: str, *,
            floating_range: tuple[float, float] | None = None,
            integer_range: tuple[int, int] | None = None):
    """Declare a read-only parameter with a descriptor and return its value.

    :raises ConfigError: the value given at start is outside the range or of another type.
    """
    descriptor = ParameterDescriptor(description=description, read_only=True)
    if floating_range is not None:
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(floating_range[0]), to_value=float(floating_range[1]))]
    if integer_range is not None:
        descriptor.integer_range = [IntegerRange(from_value=integer_range[0],
                                                 to_value=integer_range[1], step=1)]
    try:
        return node.declare_parameter(name, default, descriptor).value
    except Exception as exc:   # rclpy raises several types for bad overrides
        raise ConfigError(f'parameter {name}', str(exc).splitlines()[0]) from None


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin until shutdown; a bad config exits with code 2."""
    # Installed before rclpy.init, which chains to them: SIGINT/SIGTERM then end the spin at
    # the executor's next wake-up instead of raising KeyboardInterrupt inside a callback.
    signal.signal(signal.SIGINT, _request_shutdown)
    signal.signal(signal.SIGTERM, _request_shutdown)
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except PlannerError as exc:
        name = getattr(node, 'get_name', lambda: 'node')()
        print(f'[{name}] cannot start: {exc}', file=sys.stderr)
        return EXIT_CONFIG
    except Exception:
        # A signal can shut the context down while the executor builds its wait set; rclpy
        # then raises RCLError instead of ExternalShutdownException. That is a shutdown.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            counts = getattr(node, 'publish_counts', None)
            if counts is not None:
                # One line at exit: how many messages this process published, per topic.
                print(PUBLISHED_PREFIX + json.dumps(dict(counts), sort_keys=True), flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
