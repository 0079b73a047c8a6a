# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The whole graph as a user starts it: ``quadfloat sim`` in a subprocess.

Each run has its own ROS domain and log directory, a ``--timeout`` of its own and a
subprocess timeout on top, and reports through ``--stats`` (the plant's counters,
final state and peak tilt).  Process tests find the node processes as the children of
the ``quadfloat sim`` process (they run in their own sessions) and check in /proc that
none is left afterwards.
"""

from dataclasses import dataclass
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from rosprobe import RosHarness, unclean_markers
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Bool
import yaml

from quadfloat_ros.graph.launcher import GRAPH_NODES
from quadfloat_ros.model.geometry import quaternion_from_euler
from quadfloat_ros.nodes import NODES
from quadfloat_ros.params import default_config_path, load_config
from quadfloat_ros.ros import messages, qos
from quadfloat_ros.ros.domains import claim_domain
from quadfloat_ros.ros.process import die_with_parent
from quadfloat_ros.sim.schedule import LidarSchedule

CFG = load_config()
QUADFLOAT = Path(sys.executable).with_name('quadfloat')
MOTORS = ['motor_1', 'motor_2', 'motor_3', 'motor_4']
TICK_NS = int(round(1e9 / CFG.plant.control_rate_hz))

# The y step comes at 1 s instead of the paper's 5 s, so that a short run shows the
# whole response (the loop design gives a 5 s response time and a 15 % overshoot about
# 10 s after the step; 19 s after it, y is within a few mm of the target).
STEP_AT_1S = {'scenario.y_step_time_s': 1.0}
CLOSED_LOOP_S = 20.0
SHORT_S = 2.0
MODES = {'single': ['--single-process'], 'multi': []}

# Every test here starts whole graphs as subprocesses.
pytestmark = pytest.mark.slow


# ----------------------------------------------------------------------------- helpers
def write_config(path: Path, changes: dict[str, object]) -> Path:
    """The default parameters file with ``{'section.key': value}`` changed."""
    doc = yaml.safe_load(default_config_path().read_text())
    params = doc['/**']['ros__parameters']
    for key, value in changes.items():
        section, name = key.split('.', 1)
        params[section][name] = value
    path.write_text(yaml.safe_dump(doc))
    return path


@dataclass
class SimResult:
    """What one ``quadfloat sim`` run left behind."""

    rc: int
    out: str
    err: str
    stats: dict | None
    wall_s: float

    def describe(self) -> str:
        return (
            f'rc {self.rc} after {self.wall_s:.1f} s\nstdout:\n{self.out[-3000:]}\n'
            f'stderr:\n{self.err[-3000:]}'
        )


class Sim:
    """One ``quadfloat sim`` subprocess, output in files (children inherit them)."""

    count = 0

    def __init__(
        self,
        env: dict[str, str],
        tmp: Path,
        args: list[str],
        timeout_s: float,
        config: Path | None = None,
        stats: bool = True,
    ) -> None:
        Sim.count += 1
        tag = f'sim{Sim.count}'
        self.stats_path = tmp / f'{tag}_stats.json'
        self.out_path = tmp / f'{tag}.out'
        self.err_path = tmp / f'{tag}.err'
        self.timeout_s = timeout_s
        cmd = [str(QUADFLOAT), 'sim', *args, '--timeout', str(timeout_s)]
        if stats:
            cmd += ['--stats', str(self.stats_path)]
        if config is not None:
            cmd += ['--config', str(config)]
        self.cmd = cmd
        self._out = open(self.out_path, 'w')
        self._err = open(self.err_path, 'w')
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen(
            cmd, env=env, stdout=self._out, stderr=self._err, stdin=subprocess.DEVNULL
        )

    @property
    def pid(self) -> int:
        return self.proc.pid

    def output(self) -> str:
        return self.out_path.read_text() + self.err_path.read_text()

    def wait_for_output(self, text: str, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.output():
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise AssertionError(f'{text!r} not printed within {timeout_s} s:\n{self.output()}')

    def finish(self, timeout_s: float | None = None) -> SimResult:
        """Wait for the exit (killing it past the deadline); return what it left."""
        try:
            rc = self.proc.wait(
                timeout=timeout_s if timeout_s is not None else self.timeout_s + 20.0
            )
        except subprocess.TimeoutExpired:
            self.proc.kill()  # the nodes die with it (PR_SET_PDEATHSIG)
            self.proc.wait()
            rc = None
        finally:
            self._out.close()
            self._err.close()
        stats = json.loads(self.stats_path.read_text()) if self.stats_path.exists() else None
        result = SimResult(
            rc=rc,
            out=self.out_path.read_text(),
            err=self.err_path.read_text(),
            stats=stats,
            wall_s=time.monotonic() - self.t0,
        )
        assert rc is not None, f'quadfloat sim did not exit in time\n{result.describe()}'
        return result


def proc_children(pid: int) -> dict[int, str]:
    """Live processes whose parent is ``pid``: {pid: command line}."""
    out = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f'/proc/{entry}/stat').read_text()
            cmdline = Path(f'/proc/{entry}/cmdline').read_bytes()
        except OSError:
            continue
        # The command name may hold spaces and parentheses: fields follow the last ')'.
        fields = stat.rsplit(')', 1)[1].split()
        if int(fields[1]) == pid and fields[0] != 'Z':
            out[int(entry)] = cmdline.replace(b'\0', b' ').decode(errors='replace')
    return out


def alive(pid: int) -> bool:
    """Whether ``pid`` is a running (not zombie) process."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] != 'Z'


def node_children(sim: Sim, names=GRAPH_NODES, timeout_s: float = 60.0) -> dict[str, int]:
    """Wait until every node of ``names`` runs as a child of ``sim``; {name: pid}."""
    deadline = time.monotonic() + timeout_s
    found: dict[str, int] = {}
    while time.monotonic() < deadline:
        for pid, cmd in proc_children(sim.pid).items():
            for name in names:
                if f'-m quadfloat_ros.nodes.{name} ' in cmd + ' ':
                    found[name] = pid
        if set(found) == set(names):
            return found
        assert sim.proc.poll() is None, f'quadfloat sim ended early:\n{sim.output()}'
        time.sleep(0.05)
    raise AssertionError(f'node processes not all up within {timeout_s} s: {found}')


def assert_all_gone(pids, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(alive(p) for p in pids):
        time.sleep(0.05)
    left = [p for p in pids if alive(p)]
    for p in left:  # do not leave them to the next test
        os.kill(p, signal.SIGKILL)
    assert not left, f'processes left running: {left}'


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope='module')
def graph(tmp_path_factory):
    """Runs on a domain of this module: ``graph.run(*args)`` (cached) and ``graph.start``.

    Runs with the same arguments are made once and shared by the tests that compare
    against them (closed loop, determinism, namespace isolation).
    """
    domain, lock = claim_domain()
    tmp = tmp_path_factory.mktemp('graph')
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(domain),
        ROS_LOG_DIR=str(tmp / 'ros_log'),
        PYTHONUNBUFFERED='1',
    )
    step_config = write_config(tmp / 'step_at_1s.yaml', STEP_AT_1S)
    cache: dict[tuple, SimResult] = {}

    class Graph:
        def __init__(self):
            self.env, self.tmp, self.step_config = env, tmp, step_config

        def run(self, *args, timeout_s=40.0, config=None):
            config = config or step_config
            key = (args, str(config))
            if key not in cache:
                cache[key] = Sim(env, tmp, list(args), timeout_s, config).finish()
            return cache[key]

        def start(self, *args, timeout_s=60.0, config=None):
            return Sim(env, tmp, list(args), timeout_s, config or step_config)

    try:
        yield Graph()
    finally:
        lock.close()


def assert_clean(result: SimResult) -> None:
    """No traceback, fatal log or use of a dead context anywhere in the run's output."""
    found = unclean_markers(result.out + result.err)
    assert not found, f'unclean end ({", ".join(found)}):\n{result.describe()}'


def _ok(result: SimResult) -> dict:
    assert result.rc == 0, result.describe()
    assert_clean(result)
    assert result.stats is not None, 'no --stats file\n' + result.describe()
    return result.stats


# ----------------------------------------------------------------------------- closed loop
@pytest.fixture(scope='module')
def y_step_reference(graph):
    """The pure closed-loop reference of the same run (same config, seed, sensors)."""
    from quadfloat_ros.sim.closed_loop import simulate
    from quadfloat_ros.sim.scenario import build_scenario

    cfg = load_config(graph.step_config)
    return simulate(
        cfg, build_scenario('y-step', cfg.scenario), duration_s=CLOSED_LOOP_S, sensors='models'
    )


@pytest.mark.parametrize('mode', list(MODES))
def test_closed_loop_y_step_matches_the_reference_level(graph, mode, y_step_reference):
    # The calibrated y step settles in ~125 s (Table 1: 148 s), longer than a test may
    # run on the graph.  So the graph's run is checked against the pure closed-loop
    # reference (core.closed_loop, whose convergence and Table 1 figures are
    # test_paper_targets.py's), state by state, and for the paper's tilt limit.
    res = graph.run(
        '--scenario', 'y-step', '--duration', str(CLOSED_LOOP_S), *MODES[mode], timeout_s=90.0
    )
    stats = _ok(res)
    ref = y_step_reference
    assert ref.t_s[-1] == pytest.approx(CLOSED_LOOP_S)
    np.testing.assert_allclose(stats['final_state'], ref.states[-1], rtol=0, atol=1e-9)
    y = stats['final_state'][1]
    # On its way: 1 s step, 19 s later the vehicle has crossed a good part of the 0.1 m.
    assert 0.03 < y < 0.2, stats['final_state']
    # |phi|, |theta| < 0.1 rad throughout (the plant's running maxima).
    assert stats['max_abs_roll_rad'] < 0.1 and stats['max_abs_pitch_rad'] < 0.1
    assert stats['max_abs_roll_rad'] == pytest.approx(
        float(np.max(np.abs(ref.states[:, 3]))), abs=1e-9
    )
    assert stats['deadline_misses'] == 0
    assert stats['rejected_commands'] == 0
    assert stats['ticks'] == round(CLOSED_LOOP_S * CFG.plant.control_rate_hz)
    assert stats['mode'] == 'lockstep'


def test_current_and_waves_from_the_command_line_match_the_closed_loop(graph):
    """quadfloat sim --current and --waves reach the plant: the graph ends on the closed
    loop's state in the same current and waves (IMU and LiDAR models), and not on the
    still-water one."""
    from quadfloat_ros.sim.closed_loop import simulate
    from quadfloat_ros.sim.scenario import build_scenario

    stats = _ok(
        graph.run(
            '--scenario',
            'hold',
            '--duration',
            str(SHORT_S),
            '--current',
            '0.1,0.7854',
            '--waves',
            '0.001',
            '--single-process',
        )
    )
    cfg = load_config(graph.step_config)
    moving = cfg.replace(
        'environment',
        current_speed_m_s=0.1,
        current_direction_rad=0.7854,
        waves_enabled=True,
        waves_ambient_amplitude_m=0.001,
    )
    runs = [
        simulate(c, build_scenario('hold', c.scenario), duration_s=SHORT_S, sensors='models')
        for c in (moving, cfg)
    ]
    np.testing.assert_allclose(stats['final_state'], runs[0].states[-1], rtol=0, atol=1e-9)
    # The plant reports the true current (a steady uniform one here).
    np.testing.assert_allclose(
        stats['final_current_m_s'], (0.1 * np.cos(0.7854), 0.1 * np.sin(0.7854)), atol=1e-15
    )
    # Pushed towards +x +y: about 2.6 cm in 2 s against the PI (still water: < 0.1 mm).
    assert np.hypot(*(runs[0].states[-1, :2] - runs[1].states[-1, :2])) > 0.01


def test_disturbance_feedforward_from_the_command_line_matches_the_closed_loop(graph):
    """--disturbance-feedforward true starts the disturbance_estimator, and the lockstep
    graph, its estimate fed forward in a cross current, ends on the pure closed loop's
    state bit for bit (IMU and LiDAR models), not on the PI-alone one."""
    from quadfloat_ros.sim.closed_loop import simulate
    from quadfloat_ros.sim.scenario import build_scenario

    res = graph.run(
        '--scenario',
        'hold',
        '--duration',
        str(SHORT_S),
        '--current',
        '0.1,1.5708',
        '--disturbance-feedforward',
        'true',
        '--single-process',
    )
    stats = _ok(res)
    assert 'disturbance_estimator' in res.out + res.err
    cfg = load_config(graph.step_config).replace(
        'environment', current_speed_m_s=0.1, current_direction_rad=1.5708
    )
    runs = [
        simulate(c, build_scenario('hold', c.scenario), duration_s=SHORT_S, sensors='models')
        for c in (cfg.replace('controller', disturbance_feedforward=True), cfg)
    ]
    np.testing.assert_array_equal(stats['final_state'], runs[0].states[-1])
    # The feed-forward acts within the 2 s: the PI alone drifts further downstream.
    assert runs[1].states[-1, 1] - runs[0].states[-1, 1] > 0.003, (
        runs[0].states[-1, :2],
        runs[1].states[-1, :2],
    )


def recorded_yaw(bag: Path) -> dict[int, float]:
    """Ground-truth yaw of a recorded run, by stamp."""
    from quadfloat_ros.analysis.series import read_series
    from quadfloat_ros.bag import open_bag

    with open_bag(bag) as reader:
        truth = read_series(reader, ['/sim/ground_truth'])['/sim/ground_truth']
    column = truth.columns.index('yaw')
    return dict(zip(truth.t_ns.tolist(), truth.values[:, column].tolist()))


def test_psi_staircase_is_tracked(graph):
    # Eq. psi_step with two stairs of 0.1745 rad every 5 s, run on for 10 s on the last
    # one.  The yaw loop has a low phase margin (docs/control.md): it rings about each
    # stair (the paper's simulation peaks at 0.26 rad on the first, 49 % over) and is not
    # within 2 % after 5 s, so each stair is checked on average over its last 3 s (about
    # one ringing period) and the final yaw once the ringing has died down.  The run is
    # recorded (a bag is complete from t = 0), so every stair is checked.
    period, stair = CFG.scenario.psi_stair_period_s, CFG.scenario.psi_stair_rad
    n_stairs = 2
    duration = (n_stairs + 2) * period
    config = write_config(graph.tmp / 'two_stairs.yaml', {'scenario.psi_n_stairs': n_stairs})
    bag = graph.tmp / 'psi_staircase_bag'
    sim = graph.start(
        '--scenario',
        'psi-staircase',
        '--duration',
        str(duration),
        '--single-process',
        '--record',
        str(bag),
        timeout_s=60.0,
        config=config,
    )
    stats = _ok(sim.finish())
    yaw = recorded_yaw(bag)
    assert min(yaw) == 0 and max(yaw) == int(round(duration * 1e9)), 'bag not complete'
    assert stats['final_state'][5] == pytest.approx(n_stairs * stair, abs=0.01)
    samples_per_window = int(round(3.0 * CFG.plant.control_rate_hz))
    for k in range(1, n_stairs + 1):
        end = (k + 1) * period
        window = [v for ns, v in yaw.items() if end - 3.0 <= ns / 1e9 < end]
        assert len(window) == samples_per_window, (k, len(window))
        assert np.mean(window) == pytest.approx(k * stair, abs=0.1 * stair), k
        # The stair was really climbed: past half of it within a second.
        rise = [v for ns, v in yaw.items() if k * period < ns / 1e9 <= k * period + 1.0]
        assert rise and max(rise) - (k - 1) * stair > 0.5 * stair, k
    assert stats['max_abs_roll_rad'] < 0.1 and stats['max_abs_pitch_rad'] < 0.1
    assert stats['deadline_misses'] == 0


# ----------------------------------------------------------------------------- determinism
# Back-to-back runs in one domain while another process keeps a core busy: before the
# lockstep QoS fix, about one run in eight diverged (a LiDAR sample published while
# the driver's reader was still connecting was dropped, and the plant advanced without
# the answer).  Every run must now end on the very same state, bit for bit (8 runs find
# a one-in-eight divergence with a chance of 66 %; the other graph tests, each against
# the pure closed loop, find it too).
DETERMINISM_RUNS = 8
SINGLE_PROCESS_EVERY = 4  # every 4th run with all nodes in one process


@pytest.fixture
def cpu_hog():
    """A process spinning on one core for the duration of the test."""
    # Dies with the test process even if that is killed: no hog outlives the run.
    proc = subprocess.Popen([sys.executable, '-c', 'while True: pass'], preexec_fn=die_with_parent)
    try:
        yield proc
    finally:
        proc.kill()
        proc.wait()


@pytest.mark.slow
def test_lockstep_is_bit_identical_back_to_back_under_load_in_both_modes(graph, cpu_hog):
    args = ['--scenario', 'y-step', '--duration', str(SHORT_S), '--seed', '1']
    runs = []
    for k in range(DETERMINISM_RUNS):
        mode = ['--single-process'] if k % SINGLE_PROCESS_EVERY == SINGLE_PROCESS_EVERY - 1 else []
        stats = _ok(Sim(graph.env, graph.tmp, args + mode, 60.0, graph.step_config).finish())
        runs.append(
            (
                'single' if mode else 'multi',
                stats['ticks'],
                tuple(stats['final_state']),
                stats['max_abs_roll_rad'],
            )
        )
    assert cpu_hog.poll() is None, 'the CPU hog died: the runs were not under load'
    outcomes = {run[1:] for run in runs}
    first = np.array(runs[0][2])
    gaps = [
        f'{m}: {t} ticks, {np.max(np.abs(np.array(f) - first)):.3g} off' for m, t, f, _ in runs
    ]
    assert len(outcomes) == 1, f'{len(outcomes)} distinct outcomes: {gaps}'
    assert runs[0][1] == int(round(SHORT_S * 1e9 / TICK_NS))


def test_another_seed_gives_another_trajectory(graph):
    args = ('--scenario', 'y-step', '--duration', str(SHORT_S))
    a = _ok(graph.run(*args, '--seed', '1'))
    c = _ok(graph.run(*args, '--seed', '2'))
    assert c['ticks'] == a['ticks']
    diff = np.max(np.abs(np.array(c['final_state']) - np.array(a['final_state'])))
    assert diff > 1e-9, 'another seed gave the same trajectory: is the noise seeded?'


# ----------------------------------------------------------------------------- namespaces
# Shared by every vehicle of a domain by design: ROS's own topics, and /diagnostics (ROS
# convention: one absolute topic, each entry named by its node and hardware_id).
ROS_INFRASTRUCTURE = {'/rosout', '/parameter_events', '/diagnostics'}


def _shared_topics(node, namespaces):
    """Topics that nodes of more than one of ``namespaces`` publish or subscribe."""
    shared = set()
    for topic, _ in node.get_topic_names_and_types():
        if topic in ROS_INFRASTRUCTURE:
            continue
        infos = node.get_publishers_info_by_topic(topic) + node.get_subscriptions_info_by_topic(
            topic
        )
        users = {i.node_namespace for i in infos} & set(namespaces)
        if len(users) > 1:
            shared.add(topic)
    return shared


def test_two_namespaced_graphs_in_one_domain_do_not_cross_talk(graph):
    runs = {'/qf1': 'y-step', '/qf2': 'hold'}

    def args(ns, scenario):
        return [
            '--scenario',
            scenario,
            '--duration',
            str(SHORT_S),
            '--single-process',
            '--seed',
            '1',
        ] + (['--namespace', ns] if ns else [])

    ros = RosHarness(int(graph.env['ROS_DOMAIN_ID']))
    shared = set()
    next_look = [0.0]

    def done():
        # While both run, look at the graph now and then: no topic may join them.
        if time.monotonic() >= next_look[0]:
            shared.update(_shared_topics(ros.probe, runs))
            next_look[0] = time.monotonic() + 0.1
        return all(sim.proc.poll() is not None for sim in together.values())

    try:
        together = {ns: graph.start(*args(ns, sc), timeout_s=40.0) for ns, sc in runs.items()}
        ros.spin_until(done, timeout_s=60.0)
        results = {ns: sim.finish() for ns, sim in together.items()}
    finally:
        ros.close()
    assert not shared - {'/tf', '/tf_static'}, f'topics used by both vehicles: {sorted(shared)}'
    for ns, scenario in runs.items():
        shared_run = _ok(results[ns])
        alone = _ok(graph.run(*args('', scenario)))
        assert shared_run['ticks'] == alone['ticks'], (ns, shared_run['ticks'], alone['ticks'])
        np.testing.assert_allclose(
            shared_run['final_state'],
            alone['final_state'],
            rtol=0,
            atol=1e-12,
            err_msg=f'{ns} ({scenario})',
        )
        assert shared_run['rejected_commands'] == 0, ns
    # And the two scenarios really differ (y-step moves, hold stays), so crossed wires
    # between the vehicles would show in the final states.
    y1 = results['/qf1'].stats['final_state'][1]
    y2 = results['/qf2'].stats['final_state'][1]
    assert y1 > 10 * abs(y2)


def test_two_namespaced_vehicles_broadcast_two_tf_trees_that_do_not_collide(graph):
    """/tf and /tf_static are one for all vehicles (tf2's convention): the two trees
    must share no frame, each frame id carrying its vehicle's prefix. In real time, and
    stopped once both trees are seen: a 2 s lockstep run can end before a late probe is
    matched (seen in CI: only qf2's tree arrived)."""
    from tf2_msgs.msg import TFMessage

    ros = RosHarness(int(graph.env['ROS_DOMAIN_ID']))
    frames: set[tuple[str, str]] = set()
    for topic, profile in (('/tf', qos.TF), ('/tf_static', qos.TF_STATIC)):
        ros.probe.create_subscription(
            TFMessage,
            topic,
            lambda m: frames.update((t.header.frame_id, t.child_frame_id) for t in m.transforms),
            profile,
        )
    wanted = {('qf1/odom', 'qf1/base_link'), ('qf2/odom', 'qf2/base_link')}
    sims = {}
    try:
        for ns in ('/qf1', '/qf2'):
            sims[ns] = graph.start(
                *('--scenario', 'hold', '--duration', '60', '--mode', 'realtime'),
                *('--single-process', '--namespace', ns),
                timeout_s=90.0,
            )
        ros.spin_until(
            lambda: wanted <= frames or any(s.proc.poll() is not None for s in sims.values()),
            timeout_s=45.0,
        )
    finally:
        for sim in sims.values():
            if sim.proc.poll() is None:
                sim.proc.send_signal(signal.SIGINT)
        for sim in sims.values():
            sim.finish(timeout_s=30.0)
        ros.close()
    assert wanted <= frames, frames
    assert {f.split('/', 1)[0] for pair in frames for f in pair} == {'qf1', 'qf2'}, frames


# ----------------------------------------------------------------------------- no plant
def test_without_plant_a_probe_closes_the_loop_as_a_bridge(ros_env, domain_id, tmp_path):
    ns = '/bridge'
    ros = RosHarness(domain_id)
    cmds: list[JointState] = []
    try:
        ros.probe.create_subscription(
            JointState, f'{ns}/motors/thrust_cmd', cmds.append, qos.COMMAND
        )
        clocks = [
            ros.publisher(Clock, '/clock', qos.CLOCK),
            ros.probe.create_publisher(Clock, f'{ns}/clock', qos.CLOCK),
        ]
        imu = ros.publisher(Imu, f'{ns}/imu/raw', qos.SENSOR_PUB)
        front = ros.publisher(Range, f'{ns}/lidar/front/range', qos.SENSOR_PUB)
        left = ros.publisher(Range, f'{ns}/lidar/left/range', qos.SENSOR_PUB)
        # A bridge says its link is up (latched): the supervisor's pre-arm check.
        ready = ros.publisher(Bool, f'{ns}/boundary/ready', qos.LATCHED)
        ready.publish(Bool(data=True))
        n_ticks = 5
        end_s = n_ticks * TICK_NS / 1e9
        sim = Sim(
            ros_env,
            tmp_path,
            [
                '--scenario',
                'y-step',
                '--duration',
                str(end_s),
                '--no-plant',
                '--namespace',
                ns,
                '--single-process',
            ],
            timeout_s=60.0,
            stats=False,
        )
        try:
            # The graph is up when its drivers and the scenario listen to our topics
            # and its mixer publishes the command a bridge would receive.
            for topic in (f'{ns}/imu/raw', f'{ns}/lidar/front/range', f'{ns}/lidar/left/range'):
                ros.wait_for_subscribers(topic, timeout_s=60.0)
            assert ros.spin_until(lambda: any(p.get_subscription_count() for p in clocks))
            assert ros.spin_until(
                lambda: ros.probe.count_publishers(f'{ns}/motors/thrust_cmd') >= 1, 30.0
            )
            # Nobody plays the plant yet: the graph waits, commanding nothing.
            assert not ros.spin_until(lambda: cmds, timeout_s=0.5)
            assert sim.proc.poll() is None
            lp = CFG.lidar
            # A bridge's samples: level, at the centre of the pool, at rest.
            q0 = quaternion_from_euler(0.0, 0.0, 0.0)
            centre = 0.5 * CFG.environment.pool_diameter_m - lp.front_offset_m[0]
            schedule = LidarSchedule(CFG.plant.control_rate_hz, lp.rate_hz)
            for k in range(n_ticks):
                t = k * TICK_NS
                # The boundary's /clock; also under the namespace, in case each vehicle
                # gets a clock of its own (see test_two_namespaced_graphs...).
                for pub in clocks:
                    pub.publish(messages.clock_msg(t))
                # The LiDAR on the plant's schedule: in lockstep the mixer's supervisor
                # waits for the ranges and the pose of every scheduled LiDAR tick.
                if schedule.is_sample(t):
                    for pub, frame in ((front, 'lidar_front'), (left, 'lidar_left')):
                        pub.publish(
                            messages.range_msg(
                                t,
                                frame,
                                centre,
                                lp.field_of_view_rad,
                                lp.min_range_m,
                                lp.max_range_m,
                            )
                        )
                imu.publish(
                    messages.imu_msg(
                        t,
                        CFG.imu.frame_id,
                        q0,
                        (0.0, 0.0, 0.0),
                        (0.0, 0.0, CFG.vehicle.gravity_m_s2),
                        (1e-6,) * 3,
                        (1e-6,) * 3,
                        (1e-4,) * 3,
                    )
                )
                assert ros.spin_until(
                    lambda t=t: any(messages.stamp_to_ns(c.header.stamp) == t for c in cmds), 20.0
                ), f'no motors/thrust_cmd answering t = {t / 1e9:.2f} s\n{sim.output()}'
            # Every command answers one sample, once, in order.
            stamps = [messages.stamp_to_ns(c.header.stamp) for c in cmds]
            assert stamps == [k * TICK_NS for k in range(n_ticks)]
            for c in cmds:
                assert list(c.name) == MOTORS
                # At rest on the setpoint (y_d = 0 before the step): no torque, the
                # controller's base thrust shared equally.
                np.testing.assert_allclose(
                    c.effort, [CFG.controller.base_thrust_n / 4] * 4, atol=1e-6
                )
            # The bridge's clock reaches the end: the scenario ends the run.
            for pub in clocks:
                pub.publish(messages.clock_msg(n_ticks * TICK_NS))
            result = sim.finish(timeout_s=30.0)
        finally:
            if sim.proc.poll() is None:
                sim.proc.kill()
                sim.proc.wait()
    finally:
        ros.close()
    assert result.rc == 0, result.describe()
    assert_clean(result)
    started = result.out.splitlines()[0].rsplit(': ', 1)[1].split(', ')
    assert 'plant' not in started and 'mixer' in started, result.out


def test_a_sensor_data_plant_behind_no_plant_is_named_and_stops_the_graph(
    ros_env, domain_id, tmp_path
):
    """An independent lockstep plant that publishes its sensors as REP 2003 asks a driver
    to (``qos_profile_sensor_data``: best effort, volatile) behind ``--no-plant``: the
    lockstep drivers cannot take them.  The graph says so, naming the topic, that plant's
    node, the policy and the contract's profile, and stops non-zero at once instead of
    crawling until its timeout."""

    ros = RosHarness(domain_id)
    other = ros.add(Node('sensor_data_plant', context=ros.context))
    try:
        imu = other.create_publisher(Imu, 'imu/raw', qos_profile_sensor_data)
        front = other.create_publisher(Range, 'lidar/front/range', qos_profile_sensor_data)
        left = other.create_publisher(Range, 'lidar/left/range', qos_profile_sensor_data)
        timeout_s = 120.0
        sim = Sim(
            ros_env,
            tmp_path,
            ['--scenario', 'y-step', '--duration', '1', '--no-plant', '--single-process'],
            timeout_s=timeout_s,
            stats=False,
        )
        try:
            # The plant's first sample (t = 0), sent as such a plant would, while the
            # graph comes up.
            q0 = quaternion_from_euler(0.0, 0.0, 0.0)
            lp = CFG.lidar

            def send_first() -> bool:
                imu.publish(
                    messages.imu_msg(
                        0,
                        CFG.imu.frame_id,
                        q0,
                        (0.0,) * 3,
                        (0.0, 0.0, 9.81),
                        (1e-6,) * 3,
                        (1e-6,) * 3,
                        (1e-4,) * 3,
                    )
                )
                for pub, frame in ((front, 'lidar_front'), (left, 'lidar_left')):
                    pub.publish(
                        messages.range_msg(
                            0, frame, 1.0, lp.field_of_view_rad, lp.min_range_m, lp.max_range_m
                        )
                    )
                return sim.proc.poll() is not None

            ros.spin_until(send_first, timeout_s=60.0)
            result = sim.finish(timeout_s=30.0)
        finally:
            if sim.proc.poll() is None:
                sim.proc.kill()
                sim.proc.wait()
    finally:
        ros.close()
    text = result.out + result.err
    assert result.rc not in (0, None), result.describe()
    # Well before the run's own timeout: it stopped because of the QoS, not of time.
    assert result.wall_s < 60.0, result.describe()
    topics = ('/imu/raw', '/lidar/front/range', '/lidar/left/range')
    lines = [m for m in text.splitlines() if any(f'incompatible QoS on {t},' in m for t in topics)]
    assert lines, result.describe()
    line = lines[0]
    assert 'publisher /sensor_data_plant offers best effort, volatile' in line, line
    assert 'policy RELIABILITY' in line, line
    assert 'asks for reliable, transient local, depth 1000' in line, line
    assert 'plant.mode lockstep' in line and 'plant.mode realtime' in line, line
    assert 'graph stopped by an error: IncompatibleQos' in result.out, result.describe()
    # One error per topic and node, not one per sample.
    for t in topics:
        assert sum('[ERROR]' in m and f'on {t},' in m for m in lines) <= 1, result.describe()
    assert 'ETA' not in text


# ----------------------------------------------------------------------------- processes
def test_killed_node_stops_the_graph_non_zero_and_leaves_nothing(ros_env, tmp_path):
    sim = Sim(
        ros_env,
        tmp_path,
        ['--scenario', 'hold', '--duration', '200'],
        timeout_s=120.0,
        config=None,
    )
    try:
        children = node_children(sim)
        sim.wait_for_output('plant up')
        os.kill(children['controller'], signal.SIGKILL)
        result = sim.finish(timeout_s=30.0)
    finally:
        if sim.proc.poll() is None:
            sim.proc.kill()
    assert result.rc not in (0, None), result.describe()
    assert "'controller'" in result.out + result.err, result.describe()
    assert 'signal 9' in result.out + result.err
    assert_all_gone(children.values())


@pytest.mark.parametrize('mode', list(MODES))
def test_ctrl_c_stops_everything_with_130(ros_env, domain_id, tmp_path, mode):
    sim = Sim(
        ros_env,
        tmp_path,
        ['--scenario', 'hold', '--duration', '200', *MODES[mode]],
        timeout_s=120.0,
        config=None,
    )
    try:
        if mode == 'multi':
            pids = list(node_children(sim).values())
        sim.wait_for_output('plant up')
        if mode == 'single':
            pids = list(proc_children(sim.pid))
        # Ctrl-C a running loop, not a start-up: wait for sim time to pass (bounded;
        # whether the loop runs at all is the closed-loop tests' business).
        ros = RosHarness(domain_id)
        try:
            clock = ros.listen(Clock, '/clock', qos.CLOCK)
            ros.spin_until(lambda: any(m.clock.sec >= 1 for m in clock), timeout_s=30.0)
        finally:
            ros.close()
        os.kill(sim.pid, signal.SIGINT)
        result = sim.finish(timeout_s=20.0)
    finally:
        if sim.proc.poll() is None:
            sim.proc.kill()
    assert result.rc == 130, result.describe()
    assert_clean(result)
    assert_all_gone(pids)
    # Forwarded, not escalated: the plant shut down cleanly and wrote its counters.
    assert result.stats is not None, (
        'the plant did not close cleanly on Ctrl-C\n' + result.describe()
    )
    assert result.stats['ticks'] > 0


def test_every_node_prints_usage(ros_env):
    procs = {}
    for name in NODES:
        procs[(name, 'quadfloat node')] = subprocess.Popen(
            [str(QUADFLOAT), 'node', name, '--help'],
            env=ros_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs[(name, 'python -m')] = subprocess.Popen(
            [sys.executable, '-m', f'quadfloat_ros.nodes.{name}', '--help'],
            env=ros_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
    failures = []
    for (name, how), proc in procs.items():
        try:
            out, err = proc.communicate(timeout=60.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            failures.append(f'{how} {name} --help: did not exit')
            continue
        if proc.returncode != 0 or 'usage:' not in out or name not in out:
            failures.append(f'{how} {name} --help: rc {proc.returncode}\n{out}\n{err}')
    assert not failures, '\n'.join(failures)
    assert set(GRAPH_NODES) <= set(NODES)


@pytest.mark.parametrize(
    'key,value',
    [
        ('vehicle.mass_kg', -1.0),  # the schema rejects it
        ('plant.physics_rate_hz', 150.0),  # not a multiple of the 100 Hz control rate
        ('environment.start_x_m', 5.0),  # outside the 1.5 m pool
    ],
)
def test_bad_parameter_in_config_exits_2_naming_it(ros_env, tmp_path, key, value):
    config = write_config(tmp_path / 'bad.yaml', {key: value})
    sim = Sim(
        ros_env, tmp_path, ['--scenario', 'hold', '--duration', '1'], timeout_s=60.0, config=config
    )
    result = sim.finish(timeout_s=80.0)
    assert result.rc == 2, result.describe()
    assert key in result.err, result.describe()
    assert result.stats is None


def test_config_helper_changes_only_what_it_is_told(tmp_path):
    # Known answer for the helper the tests above rely on.
    path = write_config(tmp_path / 'c.yaml', {'scenario.y_step_time_s': 1.0})
    cfg = load_config(path)
    assert cfg.scenario.y_step_time_s == 1.0
    assert cfg.vehicle == CFG.vehicle and cfg.plant == CFG.plant
    assert not math.isclose(CFG.scenario.y_step_time_s, 1.0)
