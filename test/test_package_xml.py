# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""package.xml declares every import, and rosdep can resolve every key it names.

The imports are read from the sources (``ast``), not guessed: every module the package
and its launch file import is the standard library, the package itself, or an
``exec_depend``; every module the tests import is one of those or a ``test_depend``.
Keys the ROS rosdep database lacks must be defined in ``rosdep/quadfloat.yaml``.
"""

import ast
from pathlib import Path
import subprocess
import sys

from catkin_pkg.package import parse_package
import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = parse_package(str(ROOT / 'package.xml'))
EXEC = {d.name for d in PACKAGE.exec_depends}
TEST = {d.name for d in PACKAGE.test_depends}
LOCAL_KEYS = yaml.safe_load((ROOT / 'rosdep' / 'quadfloat.yaml').read_text())

# The rosdep key that provides each top-level module (ROS packages are their own key).
KEY_OF_MODULE = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'mpl_toolkits': 'python3-matplotlib',  # matplotlib's 3D axes (the view's rendering)
    'serial': 'python3-serial',
    'foxglove': 'python3-foxglove-sdk-pip',
    'websockets': 'python3-websockets-pip',
    'google': 'python3-protobuf-pip',  # google.protobuf
    'rosbags': 'python3-rosbags-pip',
    'lz4': 'python3-lz4',
    'backports': 'python3-backports-zstd-pip',
    'mcap': 'python3-mcap-pip',
    'mcap_ros2': 'python3-mcap-ros2-support-pip',
    'control': 'python3-control-pip',
    'pytest': 'python3-pytest',
    'catkin_pkg': 'python3-catkin-pkg',
    'urdf_parser_py': 'urdfdom_py',
}
ROS_PACKAGES = {
    'rclpy',
    'builtin_interfaces',
    'std_msgs',
    'geometry_msgs',
    'sensor_msgs',
    'nav_msgs',
    'rosgraph_msgs',
    'rcl_interfaces',
    'ament_index_python',
    'launch',
    'launch_ros',
    'std_srvs',
    'diagnostic_msgs',
    'lifecycle_msgs',
    'tf2_msgs',
    'urdfdom_py',
}
# Keys in the ROS rosdep database (rosdistro rosdep/*.yaml, or ROS packages).
ROSDISTRO_KEYS = ROS_PACKAGES | {
    'python3-numpy',
    'python3-scipy',
    'python3-yaml',
    'python3-matplotlib',
    'python3-pytest',
    'python3-pytest-timeout',
    'python3-catkin-pkg',
    'python3-serial',
}
# `compression` is the standard library's from Python 3.14 (compression.zstd).
STDLIB = set(sys.stdlib_module_names) | {'compression'}


def _tracked(*parts: str) -> set[Path]:
    """Files git tracks under ``parts`` (everything there without a git checkout)."""
    try:
        out = subprocess.run(
            ['git', 'ls-files', *parts],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        ).stdout.split()
        return {ROOT / p for p in out if p.endswith('.py')}
    except (OSError, subprocess.SubprocessError):
        return {p for part in parts for p in (ROOT / part).rglob('*.py')}


def _imports(files: set[Path]) -> dict[str, set[str]]:
    """``{top-level module: {files importing it}}``, relative imports left out."""
    found: dict[str, set[str]] = {}
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                found.setdefault(name.split('.')[0], set()).add(path.name)
    return found


def _needed(modules: dict[str, set[str]], own: set[str]) -> dict[str, str]:
    """``{key: module}`` of the third-party modules; fails on a module with no key."""
    unknown = {
        m: sorted(f)
        for m, f in modules.items()
        if m not in STDLIB and m not in own and m not in ROS_PACKAGES and m not in KEY_OF_MODULE
    }
    assert not unknown, f'imports with no rosdep key in KEY_OF_MODULE: {unknown}'
    return {KEY_OF_MODULE.get(m, m): m for m in modules if m not in STDLIB and m not in own}


def test_every_runtime_import_is_an_exec_depend():
    needed = _needed(_imports(_tracked('quadfloat_ros', 'launch')), {'quadfloat_ros'})
    assert {'python3-lz4', 'python3-backports-zstd-pip', 'launch_ros'} <= set(needed)
    missing = {k: m for k, m in needed.items() if k not in EXEC}
    assert not missing, f'imported by the package, not an exec_depend: {missing}'


def test_every_test_import_is_declared():
    test_dir = _tracked('test')
    # the tests' own helpers, the package, and the bench scripts a test imports
    own = {p.stem for p in test_dir | _tracked('bench')} | {'quadfloat_ros'}
    needed = _needed(_imports(test_dir), own)
    assert 'python3-mcap-ros2-support-pip' in needed
    missing = {k: m for k, m in needed.items() if k not in EXEC and k not in TEST}
    assert not missing, f'imported by the tests, not declared: {missing}'


def test_setup_cfg_test_plugins_are_declared():
    # pytest-timeout: setup.cfg's `timeout =` needs the plugin, never imported.
    assert 'timeout = ' in (ROOT / 'setup.cfg').read_text()
    assert 'python3-pytest-timeout' in TEST


@pytest.mark.parametrize('key', sorted(EXEC | TEST))
def test_every_key_resolves(key):
    if key in ROSDISTRO_KEYS:
        return
    assert key in LOCAL_KEYS, (
        f'{key}: neither in the ROS rosdep database nor in rosdep/quadfloat.yaml'
    )
    rule = LOCAL_KEYS[key]
    assert set(rule) >= {'debian', 'ubuntu'}, rule
    if key.endswith('-pip'):
        assert all(rule[os_]['pip']['packages'] for os_ in ('debian', 'ubuntu')), rule


def test_local_keys_are_used_and_pip_packages_are_the_pinned_ones():
    used = EXEC | TEST
    assert set(LOCAL_KEYS) <= used, set(LOCAL_KEYS) - used
    pinned = {
        line.split('==')[0].strip().lower()
        for line in (ROOT / 'requirements.lock').read_text().splitlines()
        if '==' in line and not line.startswith('#')
    }
    for key, rule in LOCAL_KEYS.items():
        if key.endswith('-pip'):
            for name in rule['ubuntu']['pip']['packages']:
                assert name.lower() in pinned, f'{key}: {name} is not in requirements.lock'


def test_package_xml_is_valid():
    PACKAGE.validate()
    assert PACKAGE.package_format == 3 and PACKAGE.get_build_type() == 'ament_python'
