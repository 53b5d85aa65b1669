"""The package as ROS users get it: colcon build, installed executables, share files."""

import os
import shutil
import subprocess
import sys
import time

from catkin_pkg.package import parse_package
from conftest import CONFIG, ros_child_env, unique_domain_id
from fault_tolerant_planner.core.coefficient_file import load_coefficient_file
from fault_tolerant_planner.nodes.qos import STREAM
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState

REPO = CONFIG.parent
EXECUTABLES = ('planner_node', 'fault_monitor_node', 'sim_arm_node', 'recorder_node',
               'ftplanner')


def test_package_xml_is_format_3_ament_python():
    package = parse_package(str(REPO / 'package.xml'))
    assert package.package_format == 3 and package.name == 'fault_tolerant_planner'
    assert package.get_build_type() == 'ament_python'
    depends = {d.name for d in package.exec_depends}
    assert {'rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'diagnostic_msgs',
            'python3-numpy', 'python3-scipy', 'python3-yaml'} <= depends
    assert 'python3-pytest' in {d.name for d in package.test_depends}
    assert (REPO / 'resource' / 'fault_tolerant_planner').is_file()


@pytest.fixture(scope='module')
def installed(tmp_path_factory):
    root = tmp_path_factory.mktemp('colcon')
    colcon = shutil.which('colcon', path=os.path.dirname(sys.executable))
    assert colcon, 'colcon-common-extensions is a test requirement'
    done = subprocess.run(
        [colcon, '--log-base', str(root / 'log'), 'build', '--base-paths', str(REPO),
         '--build-base', str(root / 'build'), '--install-base', str(root / 'install')],
        cwd=root, capture_output=True, text=True, env=ros_child_env(0), timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return root / 'install' / 'fault_tolerant_planner'


@pytest.mark.graph
@pytest.mark.slow
def test_colcon_installs_what_ros2_run_and_launch_use(installed):
    for executable in EXECUTABLES:
        path = installed / 'lib' / 'fault_tolerant_planner' / executable
        assert path.is_file() and os.access(path, os.X_OK), executable
    share = installed / 'share' / 'fault_tolerant_planner'
    assert (share / 'package.xml').is_file()
    assert (share / 'launch' / 'bringup.launch.py').is_file()
    for name in ('ssrms_arm.yaml', 'scenario_4_2.yaml', 'scenario_4_3.yaml', 'nodes.yaml',
                 'ck_scenario_4_3_joint_2.yaml'):
        assert (share / 'config' / name).is_file(), name
    index = installed / 'share' / 'ament_index' / 'resource_index' / 'packages'
    assert (index / 'fault_tolerant_planner').is_file()


@pytest.mark.graph
@pytest.mark.slow
def test_installed_executable_starts_a_node_on_the_graph(installed, tmp_path):
    domain = unique_domain_id()
    env = ros_child_env(domain)
    site = next((installed / 'lib').glob('python3.*/site-packages'))
    env['PYTHONPATH'] = os.pathsep.join([str(site)] + [
        p for p in env['PYTHONPATH'].split(os.pathsep) if p and p != str(REPO)])
    env['AMENT_PREFIX_PATH'] = os.pathsep.join([str(installed), env['AMENT_PREFIX_PATH']])
    executable = installed / 'lib' / 'fault_tolerant_planner' / 'sim_arm_node'
    share_params = installed / 'share' / 'fault_tolerant_planner' / 'config' / 'nodes.yaml'
    # The shipped nodes.yaml holds joint_states back until three subscribers (planner, monitor,
    # recorder) match; this probe is the only one.
    process = subprocess.Popen([str(executable), '--ros-args', '--params-file',
                                str(share_params), '-p', 'wait_for_subscribers:=1'],
                               cwd=tmp_path, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('probe', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    states = []
    node.create_subscription(JointState, 'joint_states', states.append, STREAM)
    try:
        deadline = time.monotonic() + 20
        while not ('sim_arm' in node.get_node_names() and states):
            assert process.poll() is None, process.stdout.read().decode()[-2000:]
            assert time.monotonic() < deadline, 'installed sim_arm_node never appeared'
            executor.spin_once(timeout_sec=0.05)
        assert len(states[-1].position) == 7
    finally:
        process.terminate()
        output = process.communicate(timeout=10)[0].decode()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert process.returncode == 0, output[-2000:]


def test_launch_file_names_every_executable():
    text = (REPO / 'launch' / 'bringup.launch.py').read_text()
    compile(text, 'bringup.launch.py', 'exec')
    for executable in EXECUTABLES[:-1]:
        assert f"'{executable}'" in text


def test_shipped_coefficient_file_is_current(scenario_43, tmp_path):
    from fault_tolerant_planner.tools.cli import main
    shipped = load_coefficient_file(CONFIG / 'ck_scenario_4_3_joint_2.yaml',
                                    scenario=scenario_43, locked_joint='joint_2')
    fresh_file = tmp_path / 'ck.yaml'
    assert main(['precompute', '--scenario', str(CONFIG / 'scenario_4_3.yaml'), '--out',
                 str(fresh_file), '--quiet']) == 0
    fresh = load_coefficient_file(fresh_file)
    assert shipped.function.segments == fresh.function.segments
    assert shipped.function.coefficients == pytest.approx(fresh.function.coefficients,
                                                          rel=1e-9, abs=1e-15)
