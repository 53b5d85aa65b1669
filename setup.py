"""Build script of the fault_tolerant_planner ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'fault_tolerant_planner'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', sorted(glob('config/*.yaml') + glob('config/*.urdf'))),
        ('share/' + PACKAGE + '/launch', sorted(glob('launch/*.launch.py'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='fault_tolerant_planner maintainers',
    maintainer_email='maintainers@fault-tolerant-planner.invalid',
    description='Joint-lock tolerant resolved-rate planner with velocity-jump compensation.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'ftplanner = fault_tolerant_planner.tools.cli:main',
            'planner_node = fault_tolerant_planner.nodes.executables:planner_node',
            'fault_monitor_node = fault_tolerant_planner.nodes.executables:fault_monitor_node',
            'sim_arm_node = fault_tolerant_planner.nodes.executables:sim_arm_node',
            'recorder_node = fault_tolerant_planner.nodes.executables:recorder_node',
        ],
    },
)
