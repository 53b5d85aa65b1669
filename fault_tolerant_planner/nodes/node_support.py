"""Parameter declaration and the Jazzy main loop shared by the nodes."""

import sys
from collections.abc import Callable

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from fault_tolerant_planner.core.errors import ConfigError, PlannerError

EXIT_CONFIG = 2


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
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
