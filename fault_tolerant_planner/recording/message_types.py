"""
Python classes of ROS 2 message types, by interface name (``pkg/msg/Type``) and back.

The message packages are imported on demand (``importlib``); nothing here imports rclpy. The
recorder and the log review both resolve a recorded type name through this module.
"""

import importlib


def import_message_type(type_name: str) -> type:
    """
    Return the Python class of ``pkg/msg/Type``.

    :raises ValueError: the name is malformed or the type is not installed.
    """
    parts = type_name.split('/')
    if len(parts) != 3 or not all(parts):
        raise ValueError(f'type name {type_name!r} is not of the form pkg/msg/Type')
    try:
        module = importlib.import_module(f'{parts[0]}.{parts[1]}')
        return getattr(module, parts[2])
    except (ImportError, AttributeError) as error:
        raise ValueError(f'type {type_name} is not installed: {error}') from None


def message_type_name(message: object) -> str:
    """
    Return the interface name (``pkg/msg/Type``) of a generated message instance.

    The generated classes live in ``pkg.msg._module``; the name is read from there.

    :raises ValueError: ``message`` is not an instance of a generated ROS message class.
    """
    cls = type(message)
    parts = cls.__module__.split('.')
    if len(parts) < 2 or parts[1] not in ('msg', 'srv', 'action'):
        raise ValueError(f'{cls.__module__}.{cls.__name__} is not a ROS message class')
    return f'{parts[0]}/{parts[1]}/{cls.__name__}'
