from glob import glob
import sys

from setuptools import find_packages, setup

package_name = 'quadfloat_ros'

# Each node is one executable, as `ros2 run quadfloat_ros <name>` expects.
# (quadfloat_ros/nodes/__init__.py NODES lists the same names; a test checks.)
NODE_EXECUTABLES = {
    'plant': 'quadfloat_ros.nodes.plant:main',
    'imu_driver': 'quadfloat_ros.nodes.imu_driver:main',
    'lidar_driver': 'quadfloat_ros.nodes.lidar_driver:main',
    'controller': 'quadfloat_ros.nodes.controller:main',
    'disturbance_estimator': 'quadfloat_ros.nodes.disturbance_estimator:main',
    'mixer': 'quadfloat_ros.nodes.mixer:main',
    'scenario': 'quadfloat_ros.nodes.scenario:main',
    'mission': 'quadfloat_ros.nodes.mission:main',
    'recorder': 'quadfloat_ros.nodes.recorder:main',
    'player': 'quadfloat_ros.nodes.player:main',
    'teensy_bridge': 'quadfloat_ros.nodes.teensy_bridge:main',
    'view': 'quadfloat_ros.nodes.view:main',
}

# Where the node executables go.  colcon installs with `setup.py install` (or `develop`
# with --symlink-install), which write every console script into lib/quadfloat_ros
# (setup.cfg: install_scripts, script_dir), where `ros2 run` looks.  pip instead builds a
# wheel (PEP 517/660: `setup.py dist_info`, `editable_wheel`, `bdist_wheel`) and puts
# every console script of it into the environment's bin/, on PATH, where names like
# `plant` or `mixer` do not belong: a pip install gets `quadfloat` alone, and
# `quadfloat node NAME` runs any node.
SETUPTOOLS_INSTALL = bool({'install', 'develop'} & set(sys.argv[1:]))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Quad-float developers',
    maintainer_email='quadfloat-dev@example.com',
    description=(
        'ROS 2 stack of the Quad-float amphibious quad-rotor: plant, drivers, PI control, mixer.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'quadfloat = quadfloat_ros.cli.main:main',
        ]
        + (
            [f'{name} = {target}' for name, target in NODE_EXECUTABLES.items()]
            if SETUPTOOLS_INSTALL
            else []
        ),
    },
)
