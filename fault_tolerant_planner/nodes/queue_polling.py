"""
Take the queued messages of raw subscriptions without one executor callback per message.

Why this exists: the recorder must keep up with 4 topics at 1 kHz with nothing lost. Through
the executor, every message costs a callback dispatch (about 220 µs in rclpy 7.1 on this
machine, most of it the executor's per-wake-up work), and the executor falls behind;
``bench/bench_recorder.py`` measures both ways side by side (public callbacks vs this poll).
Taking the queued messages in a loop every few milliseconds costs a fraction of that.

rclpy has no public call that takes a message from a subscription outside the executor, so
this module uses the subscription handle's ``take_message`` (rclpy's own executor calls the
same). It is the package's only use of a private rclpy path: :func:`polling_supported` checks
the rclpy version it was written against (7.x, Jazzy) and that the handle has the method;
elsewhere the recorder falls back to plain callbacks of the public API.
"""

from collections.abc import Iterator
from importlib import metadata

from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle

SUPPORTED_RCLPY_MAJOR = 7
"""The rclpy major version (Jazzy) whose subscription handles this was written against."""


def _rclpy_major() -> int | None:
    for distribution in ('ros-jazzy-rclpy', 'ros-rclpy', 'rclpy'):
        try:
            return int(metadata.version(distribution).split('.')[0])
        except (metadata.PackageNotFoundError, ValueError):
            continue
    return None


def polling_supported(subscription) -> bool:
    """Tell whether :func:`take_queued` works with this rclpy and ``subscription``."""
    return (_rclpy_major() == SUPPORTED_RCLPY_MAJOR
            and callable(getattr(getattr(subscription, 'handle', None), 'take_message', None)))


class PolledGroup(CallbackGroup):
    """The callback group of polled subscriptions: the executor never runs them."""

    def can_execute(self, entity: object) -> bool:
        """Never: their messages are taken by :func:`take_queued`."""
        return False


def take_queued(subscription, limit: int) -> Iterator[tuple[bytes, dict]]:
    """
    Yield up to ``limit`` queued ``(serialized message, message info)`` of a raw subscription.

    Stops early when the queue is empty or the subscription was destroyed.
    """
    handle, message_type = subscription.handle, subscription.msg_type
    for _ in range(limit):
        try:
            with handle:
                taken = handle.take_message(message_type, True)
        except InvalidHandle:
            return
        if taken is None:
            return
        yield taken
