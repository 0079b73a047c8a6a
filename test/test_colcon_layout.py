# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The package is a real ament_python package: colcon builds it as ROS would."""

import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

# colcon builds the package in a temporary workspace.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
PACKAGE_PARTS = [
    'package.xml',
    'setup.py',
    'setup.cfg',
    'resource',
    'config',
    'launch',
    'quadfloat_ros',
]


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Build the package with colcon in a temporary workspace; return its root."""
    ws = tmp_path_factory.mktemp('colcon_ws')
    src = ws / 'src' / 'quadfloat_ros'
    src.mkdir(parents=True)
    for part in PACKAGE_PARTS:
        origin = ROOT / part
        if origin.is_dir():
            shutil.copytree(
                origin, src / part, ignore=shutil.ignore_patterns('__pycache__', '*.egg-info')
            )
        else:
            shutil.copy2(origin, src / part)
    env = dict(os.environ, PATH=f'{BIN}{os.pathsep}{os.environ["PATH"]}')
    listing = subprocess.run(
        [str(BIN / 'colcon'), 'list'], cwd=ws, env=env, capture_output=True, text=True, timeout=120
    )
    assert listing.returncode == 0, listing.stderr
    build = subprocess.run(
        [str(BIN / 'colcon'), 'build', '--event-handlers', 'console_direct-'],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    return ws, listing.stdout, env


def test_recognised_as_ament_python(workspace):
    _, listing, _ = workspace
    fields = listing.split()
    assert fields[0] == 'quadfloat_ros'
    assert fields[-1] == '(ros.ament_python)', listing


def test_install_layout(workspace):
    ws, _, _ = workspace
    share = ws / 'install' / 'quadfloat_ros' / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'quadfloat_ros').is_file()
    assert (share / 'quadfloat_ros' / 'package.xml').is_file()
    assert (share / 'quadfloat_ros' / 'config' / 'quadfloat.yaml').is_file()
    assert (share / 'quadfloat_ros' / 'launch' / 'quadfloat.launch.py').is_file()


def test_installed_launch_file_describes_the_graph(workspace):
    """``ros2 launch quadfloat_ros quadfloat.launch.py`` reads the installed file, which
    imports the installed package; run here against the launch stand-ins."""
    ws, _, env = workspace
    launch_file = (
        ws
        / 'install'
        / 'quadfloat_ros'
        / 'share'
        / 'quadfloat_ros'
        / 'launch'
        / 'quadfloat.launch.py'
    )
    script = (
        'import sys; sys.path.insert(0, sys.argv[1]); '
        'import launch_stubs, quadfloat_ros.graph.description as g; from pathlib import Path; '
        'nodes = launch_stubs.launch_nodes(Path(sys.argv[2]), {"namespace": "/qf2"}); '
        'print(g.__file__); print(" ".join(n.executable for n in nodes)); '
        'print(nodes[0].parameters[0])'
    )
    out = subprocess.run(
        _sourced(
            ws,
            f'cd / && "{sys.executable}" -c \'{script}\' '
            f'"{Path(__file__).parent}" "{launch_file}"',
        ),
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 0, out.stderr
    module, executables, params_file = out.stdout.split('\n')[:3]
    assert module.startswith(str(ws / 'install')), module
    assert executables == 'scenario mixer controller lidar_driver imu_driver plant'
    # The default parameters file is the installed one, found through the ament index.
    assert params_file == str(launch_file.parent.parent / 'config' / 'quadfloat.yaml')


def _sourced(ws, command):
    return ['bash', '-c', f'. "{ws}/install/setup.sh" && {command}']


def test_ament_index_finds_the_package(workspace):
    ws, _, env = workspace
    out = subprocess.run(
        _sourced(
            ws,
            f'"{sys.executable}" -c "from ament_index_python.packages import '
            f"get_package_prefix; print(get_package_prefix('quadfloat_ros'))\"",
        ),
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ws,
    )
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == ws / 'install' / 'quadfloat_ros'


def test_every_executable_starts(workspace):
    ws, _, env = workspace
    lib = ws / 'install' / 'quadfloat_ros' / 'lib' / 'quadfloat_ros'
    executables = sorted(p for p in lib.iterdir() if os.access(p, os.X_OK))
    from quadfloat_ros.nodes import NODES

    assert {'quadfloat', *NODES} <= {p.name for p in executables}
    for exe in executables:
        # `ros2 run` executes exactly this file; the installed package must import from
        # the install tree, not from the source checkout.
        out = subprocess.run(
            _sourced(ws, f'cd / && "{exe}" --help'),
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert out.returncode == 0, f'{exe.name}: {out.stdout}{out.stderr}'
        assert 'usage' in out.stdout.lower(), f'{exe.name}: {out.stdout}'


def test_pip_puts_only_quadfloat_on_path(tmp_path):
    """pip (``pip install [-e] .``, as ``make`` runs it) builds a wheel and installs every
    console script of its metadata into the environment's bin/, on PATH: only
    ``quadfloat`` belongs there, the nodes stay in lib/quadfloat_ros and ``quadfloat node``.

    pip's PEP 517 build runs setup.py with ``dist_info`` / ``editable_wheel`` /
    ``bdist_wheel``, never ``install`` or ``develop``; ``egg_info`` writes the same
    entry points (``dist_info`` converts them) without needing the wheel package.
    """
    import configparser

    src = tmp_path / 'src'
    src.mkdir()
    for part in ('setup.py', 'setup.cfg', 'package.xml', 'resource', 'config'):
        (shutil.copytree if (ROOT / part).is_dir() else shutil.copy2)(ROOT / part, src / part)
    shutil.copytree(
        ROOT / 'quadfloat_ros', src / 'quadfloat_ros', ignore=shutil.ignore_patterns('__pycache__')
    )
    out = subprocess.run(
        [sys.executable, 'setup.py', '-q', 'egg_info', '--egg-base', str(tmp_path)],
        cwd=src,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    entry_points = configparser.ConfigParser()
    entry_points.read(tmp_path / 'quadfloat_ros.egg-info' / 'entry_points.txt')
    assert dict(entry_points['console_scripts']) == {'quadfloat': 'quadfloat_ros.cli.main:main'}


def test_setup_py_lists_every_node():
    import re

    from quadfloat_ros.nodes import NODES

    text = (ROOT / 'setup.py').read_text()
    listed = dict(re.findall(r"'(\w+)': 'quadfloat_ros\.nodes\.(\w+):main'", text))
    assert listed == {name: module.rsplit('.', 1)[1] for name, (module, _) in NODES.items()}


def test_installed_node_starts_on_the_installed_defaults(workspace, ros_env):
    """``ros2 run quadfloat_ros mixer`` with no arguments: the node finds its default
    configuration in the install's share directory through the ament index, says so,
    and runs."""
    import signal
    import time

    ws, _, env = workspace
    share = ws / 'install' / 'quadfloat_ros' / 'share' / 'quadfloat_ros'
    exe = ws / 'install' / 'quadfloat_ros' / 'lib' / 'quadfloat_ros' / 'mixer'
    log = ws / 'mixer.log'
    with open(log, 'w') as out:
        proc = subprocess.Popen(
            _sourced(ws, f'cd / && exec "{exe}"'),
            env=dict(ros_env, PATH=env['PATH']),
            stdout=out,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
        )
        expected = f'default parameters: {share}/config/quadfloat.yaml'
        deadline = time.monotonic() + 60.0
        while (
            expected not in log.read_text() and proc.poll() is None and time.monotonic() < deadline
        ):
            time.sleep(0.05)
        running = proc.poll() is None
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=30)
    assert expected in log.read_text() and running, log.read_text()
    assert rc == 130, log.read_text()
