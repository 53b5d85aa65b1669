"""The core imports no ROS: neither rclpy nor any message package."""

import pkgutil
import subprocess
import sys
from pathlib import Path

import fault_tolerant_planner.core as core

CORE = Path(core.__file__).parent


def test_core_modules_import_without_ros():
    names = [f'fault_tolerant_planner.core.{m.name}' for m in pkgutil.iter_modules([str(CORE)])]
    code = ('import sys\n' + ''.join(f'import {n}\n' for n in names)
            + 'bad = [m for m in sys.modules if m.startswith("rclpy") or m.endswith("_msgs")'
            ' or m.startswith("ament_index")]\nprint(",".join(bad))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ''
    assert len(names) >= 10


def test_core_sources_mention_no_ros_import():
    for source in CORE.glob('*.py'):
        text = source.read_text()
        assert 'import rclpy' not in text and '_msgs' not in text, source
