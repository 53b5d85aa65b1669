"""The core imports no ROS: neither rclpy nor any message or rosidl package."""

import pkgutil
import subprocess
import sys

import fault_tolerant_planner.core as core

# Modules whose presence in sys.modules means ROS was imported.
ROS_PREFIXES = ('rclpy', 'rosidl', 'rpyutils', 'ament_index', 'builtin_interfaces',
                'rcl_interfaces', 'launch')


def test_core_modules_import_without_ros():
    names = [f'fault_tolerant_planner.core.{m.name}' for m in pkgutil.iter_modules(core.__path__)]
    code = (
        'import sys\n'
        + ''.join(f'import {name}\n' for name in names)
        + f'prefixes = {ROS_PREFIXES!r}\n'
        + 'bad = [m for m in sys.modules if m.split(".")[0].startswith(prefixes)'
          ' or m.split(".")[0].endswith(("_msgs", "_srvs", "_interfaces"))]\n'
        + 'print(",".join(sorted(bad)))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == '', f'core imports ROS modules: {out.stdout.strip()}'
    assert len(names) >= 10
