# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The node graph across two hosts: the plant on one, the rest of the graph on the other.

Two network namespaces joined by a veth pair stand for the two computers
(``netns_link.VethLink``): the plant runs in one (``quadfloat node plant``, with the
parameters ``quadfloat sim`` would give it), ``quadfloat sim --no-plant`` in the other.
DDS goes over the veth only: UDPv4 without shared memory (``FASTDDS_BUILTIN_TRANSPORTS``),
discovery on the subnet plus the other side as a static peer, and nothing else to find
in either namespace (loopback and the veth end are its only interfaces).  Each test has
its own ROS domain, log directory and namespaces, removed at the end even on failure.

- Lockstep: the y step ends on the bit-identical final state of the same run on one host.
- Real time over a lossy link (nftables in the plant's namespace drops 5 % / 30 % of
  the UDP packets on the veth, both ways): the run completes, every tick without its
  command is a counted deadline miss, every late command is rejected with a logged
  reason, and no stale command drives a motor.
- Real time with the link cut for 1 s: the plant sees its command go stale and sets
  zero thrust within one tick of ``plant.command_timeout_s``; the controller reports
  the pose gap; commands flow again and the run completes.

A probe next to the plant (``two_hosts_probe.py``) records the commands that cross the
link and the plant's ``/clock``, so the test knows the sim time at every wall time.
The tests assert on counters and exit codes, never on wall-clock speed; the measured
figures are printed (``-s``) and, with ``QUADFLOAT_TWO_HOSTS_FIGURES=FILE``, written to
FILE as JSON (docs/two_hosts.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import itertools
import json
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from netns_link import LinkUnavailable, VethLink, missing_requirement
import pytest

from quadfloat_ros.cli.main import build_parser
from quadfloat_ros.cli.sim import graph_of
from quadfloat_ros.graph.launcher import ros_args
from quadfloat_ros.params import default_config_path, load_config
from quadfloat_ros.ros.process import die_with_parent

QUADFLOAT = Path(sys.executable).with_name('quadfloat')
PROBE = Path(__file__).with_name('two_hosts_probe.py')
CFG = load_config()
TICK_NS = int(round(1e9 / CFG.plant.control_rate_hz))
COMMAND_TIMEOUT_S = CFG.plant.command_timeout_s
SENSOR_TIMEOUT_S = CFG.controller.sensor_timeout_s
# The paper's design limit on roll and pitch: a tilt above it is not a safe run.
TILT_LIMIT_RAD = 0.1

LOCKSTEP_S = 8.0  # sim seconds; the y step comes at 5 s (scenario.y_step_time_s)
REALTIME_S = 6.0  # sim (= wall) seconds of each real-time run
CUT_AT_S = 2.0  # sim time after which the link is cut
CUT_S = 1.0  # how long the link stays cut (wall seconds)
RUN_TIMEOUT_S = 90.0  # quadfloat sim --timeout (wall); a hung run fails, never hangs
DISCOVERY_TIMEOUT_S = 30.0  # wall seconds for the probe to see every node across the link
DISCOVERY_ATTEMPTS = 2
START_TIMEOUT_S = 30.0  # wall seconds from the plant's start to its first command
# What the plant, stopped with SIGINT after the run, may exit with.
PLANT_STOP_CODES = (0, 130)
# Every packet carrying a command is larger than this (RTPS header, DATA, JointState).
MIN_COMMAND_BYTES = 100
FIGURES_ENV = 'QUADFLOAT_TWO_HOSTS_FIGURES'

_REASON = missing_requirement(need_nft=False)
pytestmark = [pytest.mark.skipif(_REASON is not None, reason=str(_REASON)), pytest.mark.slow]

_LOG = re.compile(
    r'^\[(?P<level>[A-Z]+)\] \[(?P<wall>\d+\.\d+)\] \[(?P<node>[^\]]+)\]: '
    r'(?P<text>.*)$',
    re.M,
)


# ----------------------------------------------------------------------------- helpers
@dataclass
class LogLine:
    """One ROS log line: level, wall time (s since the epoch), node, text."""

    level: str
    wall_s: float
    node: str
    text: str


def log_lines(text: str, node: str, contains: str) -> list[LogLine]:
    """The log lines of ``node`` in ``text`` whose message contains ``contains``."""
    return [
        LogLine(m['level'], float(m['wall']), m['node'], m['text'])
        for m in _LOG.finditer(text)
        if m['node'] == node and contains in m['text']
    ]


def number_after(text: str, prefix: str) -> float:
    """The number that follows ``prefix`` in ``text``."""
    m = re.search(re.escape(prefix) + r'\s*(-?\d+(?:\.\d+)?)', text)
    assert m is not None, f'no number after {prefix!r} in {text!r}'
    return float(m.group(1))


def dds_env(base: dict[str, str], peer_ip: str) -> dict[str, str]:
    """``base`` with DDS over UDPv4 only, discovery on the subnet and ``peer_ip``."""
    env = dict(base)
    for name in (
        'ROS_LOCALHOST_ONLY',
        'ROS_DISCOVERY_SERVER',
        'ROS_SUPER_CLIENT',
        'FASTRTPS_DEFAULT_PROFILES_FILE',
        'FASTDDS_DEFAULT_PROFILES_FILE',
    ):
        env.pop(name, None)  # any of them would override what is set here
    env.update(
        FASTDDS_BUILTIN_TRANSPORTS='UDPv4',
        ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
        ROS_STATIC_PEERS=peer_ip,
        PYTHONUNBUFFERED='1',
    )
    return env


def sim_args(mode: str, duration_s: float) -> list[str]:
    """The ``quadfloat sim`` options of a run (the same on one host and on two)."""
    return ['--scenario', 'y-step', '--duration', str(duration_s), '--seed', '1', '--mode', mode]


def plant_argv(mode: str, duration_s: float, stats_path: Path) -> list[str]:
    """The plant's command line, with exactly the parameters ``quadfloat sim`` gives it."""
    args = build_parser().parse_args(
        ['sim', *sim_args(mode, duration_s), '--stats', str(stats_path)]
    )
    nodes = graph_of(args).nodes
    overrides = dict(next(n for n in nodes if n.name == 'plant').overrides)
    # Start once the drivers on the other host read the samples, and the probe beside the
    # plant its ground truth: the run then starts with the graph connected across the
    # link, whatever the discovery took, and the probe sees it from the first tick (a
    # lockstep run could otherwise end before the probe's volatile reader matched).
    overrides['wait_for_topics'] = (
        '[imu/raw, lidar/front/range, lidar/left/range, sim/ground_truth]'
    )
    return [str(QUADFLOAT), 'node', 'plant', *ros_args(default_config_path(), '', overrides)]


class NotWithin(AssertionError):
    """A condition polled for did not hold by its deadline."""


def wait_until(
    check: Callable[[], object], timeout_s: float, what: str, procs: tuple[Proc, ...] = ()
) -> object:
    """Poll ``check`` until it returns something true; fail past the deadline or if a
    process of ``procs`` ends first."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = check()
        if value:
            return value
        for proc in procs:
            if proc.popen.poll() is not None:
                raise AssertionError(
                    f'{proc.name} ended (rc {proc.popen.returncode}) '
                    f'before {what}:\n{proc.text()[-3000:]}'
                )
        if time.monotonic() > deadline:
            raise NotWithin(f'{what}: not within {timeout_s} s')
        time.sleep(0.02)


class Proc:
    """A child process in its own session, output in a file; killed if we die."""

    def __init__(self, name: str, argv: list[str], env: dict[str, str], log: Path) -> None:
        self.name = name
        self.log = log
        self._file = open(log, 'w')
        self.popen = subprocess.Popen(
            argv,
            env=env,
            stdout=self._file,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=die_with_parent,
        )

    def text(self) -> str:
        return self.log.read_text(errors='replace')

    def wait(self, timeout_s: float) -> int | None:
        """The exit code, or None (and the process killed) past ``timeout_s``."""
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            return None

    def stop(self, timeout_s: float = 15.0) -> int | None:
        """SIGINT (as Ctrl-C), then the exit code; None if it had to be killed."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
        return self.wait(timeout_s)

    def kill(self) -> None:
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.popen.wait()
        self._file.close()


@dataclass
class ProbeLog:
    """What the probe saw: commands (stamp, wall) and plant clocks (sim, wall), in ns."""

    cmds: list[tuple[int, int]] = field(default_factory=list)
    clocks: list[tuple[int, int]] = field(default_factory=list)
    ready: bool = False
    moved_ns: int | None = None

    @classmethod
    def read(cls, path: Path) -> ProbeLog:
        log = cls()
        if not path.exists():
            return log
        for line in path.read_text().splitlines(keepends=True):
            parts = line.split()
            if not line.endswith('\n') or len(parts) != 3:
                continue  # a line being written
            if parts[0] == 'ready':
                log.ready = True
            elif parts[0] == 'moved':
                log.moved_ns = int(parts[1])
            else:
                (log.cmds if parts[0] == 'cmd' else log.clocks).append(
                    (int(parts[1]), int(parts[2]))
                )
        return log


@dataclass
class RunResult:
    """What a two-host run left: exit codes, plant stats, logs, link counters."""

    graph_rc: int | None
    plant_rc: int | None
    stats: dict | None
    plant_log: str
    graph_log: str
    wall_s: float
    veth_plant: dict
    dropped_packets: int
    probe: ProbeLog
    discovery_s: float
    failed_discoveries: list[dict]

    def describe(self) -> str:
        return (
            f'graph rc {self.graph_rc}, plant rc {self.plant_rc}, {self.wall_s:.1f} s\n'
            f'--- plant:\n{self.plant_log[-4000:]}\n--- graph:\n{self.graph_log[-4000:]}'
        )


class TwoHostRun:
    """Probe and plant in the plant's namespace, the rest of the graph in the other.

    The plant starts last, as in ``quadfloat sim``: once the probe has discovered every
    node of the other side across the link.
    """

    def __init__(
        self,
        link: VethLink,
        base_env: dict[str, str],
        tmp: Path,
        tag: str,
        mode: str,
        duration_s: float,
    ) -> None:
        self.link = link
        self.stats_path = tmp / f'{tag}_plant_stats.json'
        self.probe_path = tmp / f'{tag}_probe.txt'
        self._tmp, self._tag, self._mode, self._duration_s = tmp, tag, mode, duration_s
        self._plant_env = dds_env(base_env, link.graph.ip)
        self._graph_env = dds_env(base_env, link.plant.ip)
        self.procs: list[Proc] = []
        self.failed_discoveries: list[dict] = []
        self.t0 = self.discovery_s = 0.0

    def start(self) -> TwoHostRun:
        """Probe and graph, then (once the probe sees the whole graph) the plant.

        Discovery gets a second start if the first does not complete: now and then a
        Fast DDS participant misses the link's interface at its start and announces no
        address on it (docs/two_hosts.md); each such start is recorded with the pids
        that had no socket on the link.
        """
        self.t0 = time.monotonic()
        for attempt in range(1, DISCOVERY_ATTEMPTS + 1):
            if self.probe_path.exists():
                self.probe_path.unlink()
            self.probe = self._start(
                'probe',
                self.link.plant.exec_argv([sys.executable, str(PROBE), str(self.probe_path)]),
                self._plant_env,
                attempt,
            )
            self.graph = self._start(
                'graph',
                self.link.graph.exec_argv(
                    [
                        str(QUADFLOAT),
                        'sim',
                        '--no-plant',
                        *sim_args(self._mode, self._duration_s),
                        '--timeout',
                        str(RUN_TIMEOUT_S),
                    ]
                ),
                self._graph_env,
                attempt,
            )
            try:
                wait_until(
                    lambda: self.probe_log().ready,
                    DISCOVERY_TIMEOUT_S,
                    'discovery of the graph across the link',
                    (self.probe, self.graph),
                )
                break
            except NotWithin as exc:
                self.failed_discoveries.append(
                    {
                        side.netns: dict(side.socket_owners().items())
                        for side in (self.link.plant, self.link.graph)
                    }
                )
                self.graph.kill()
                self.probe.kill()
                if attempt == DISCOVERY_ATTEMPTS:
                    raise AssertionError(
                        f'{exc} in {attempt} starts; processes with a '
                        f'socket on the link: {self.failed_discoveries}'
                    ) from exc
        self.discovery_s = time.monotonic() - self.t0
        self.plant = self._start(
            'plant',
            self.link.plant.exec_argv(plant_argv(self._mode, self._duration_s, self.stats_path)),
            self._plant_env,
        )
        # The run is going once the plant integrates a command from across the link
        # (the mixer's match with the plant may complete after the probe's).
        wait_until(
            lambda: self.probe_log().moved_ns is not None,
            START_TIMEOUT_S,
            'the plant integrating a command from across the link',
            (self.probe, self.graph, self.plant),
        )
        return self

    def _start(self, name: str, argv: list[str], env: dict[str, str], attempt: int = 1) -> Proc:
        suffix = '' if attempt == 1 else f'_{attempt}'
        proc = Proc(name, argv, env, self._tmp / f'{self._tag}_{name}{suffix}.log')
        self.procs.append(proc)
        return proc

    def probe_log(self) -> ProbeLog:
        return ProbeLog.read(self.probe_path)

    def wait_probe(
        self, check: Callable[[ProbeLog], object], timeout_s: float, what: str
    ) -> ProbeLog:
        """Poll the probe's record until ``check`` holds; return the record."""
        found: list[ProbeLog] = []

        def probe_check():
            log = self.probe_log()
            if check(log):
                found.append(log)
                return True
            return False

        wait_until(probe_check, timeout_s, what, (self.plant, self.graph))
        return found[0]

    def finish(self) -> RunResult:
        """Wait for the graph's end, read the link's counters, stop plant and probe."""
        graph_rc = self.graph.wait(RUN_TIMEOUT_S + 30.0)
        dropped = self.link.dropped_packets()
        self.link.clear()
        veth = self.link.plant.counters()
        plant_rc = self.plant.stop()
        self.probe.stop()
        stats = json.loads(self.stats_path.read_text()) if self.stats_path.exists() else None
        return RunResult(
            graph_rc=graph_rc,
            plant_rc=plant_rc,
            stats=stats,
            plant_log=self.plant.text(),
            graph_log=self.graph.text(),
            wall_s=time.monotonic() - self.t0,
            veth_plant=veth,
            dropped_packets=dropped,
            probe=self.probe_log(),
            discovery_s=self.discovery_s,
            failed_discoveries=self.failed_discoveries,
        )

    def kill(self) -> None:
        for proc in self.procs:
            proc.kill()


def completed(res: RunResult, duration_s: float) -> dict:
    """Assert the run completed on both hosts; return the plant's stats."""
    assert res.graph_rc == 0, 'quadfloat sim --no-plant failed\n' + res.describe()
    assert res.plant_rc in PLANT_STOP_CODES, 'plant did not stop cleanly\n' + res.describe()
    assert res.stats is not None, 'the plant wrote no stats\n' + res.describe()
    assert res.stats['ticks'] == round(duration_s * 1e9 / TICK_NS), res.describe()
    return res.stats


def assert_safe(stats: dict, plant_log: str) -> list[float]:
    """Nothing unsafe reached a motor; return the ages at which a held command went stale.

    The plant integrates only commands that passed ``check_thrust_command`` (finite,
    motor_1..4, not stale, clamped to [0, T_max]); a held command that ages past
    ``plant.command_timeout_s`` becomes zero thrust at the next tick.
    """
    assert all(math.isfinite(v) for v in stats['final_state']), stats
    assert stats['clamped_commands'] == 0, stats  # the mixer never asks for more
    assert stats['max_abs_roll_rad'] < TILT_LIMIT_RAD, stats
    assert stats['max_abs_pitch_rad'] < TILT_LIMIT_RAD, stats
    ages = [
        number_after(line.text, 'command is')
        for line in log_lines(plant_log, 'plant', 'motors to zero thrust')
        if line.text.startswith('command is')
    ]
    assert len(ages) == stats['stale_holds'], (
        f'{stats["stale_holds"]} stale holds counted, {len(ages)} logged'
    )
    for age in ages:
        # Zero thrust within one tick of the timeout: never flown on a stale command.
        assert COMMAND_TIMEOUT_S < age <= COMMAND_TIMEOUT_S + TICK_NS / 1e9 + 1e-6, ages
    rejected = log_lines(plant_log, 'plant', 'motors/thrust_cmd rejected')
    assert len(rejected) == stats['rejected_commands'], (
        f'{stats["rejected_commands"]} rejected, {len(rejected)} logged'
    )
    return ages


def report(name: str, figures: dict) -> None:
    """Print the measured figures; add them to $QUADFLOAT_TWO_HOSTS_FIGURES if set."""
    print(f'\ntwo_hosts {name}: {json.dumps(figures)}')
    path = os.environ.get(FIGURES_ENV)
    if path:
        p = Path(path)
        doc = json.loads(p.read_text()) if p.exists() else {}
        doc[name] = figures
        p.write_text(json.dumps(doc, indent=2) + '\n')


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture
def link():
    """Two fresh namespaces joined by a veth pair; removed at the end, even on failure."""
    try:
        pair = VethLink()
    except LinkUnavailable as exc:
        pytest.skip(str(exc))
    try:
        yield pair
    finally:
        pair.close()


@pytest.fixture
def lossy_link(link):
    """The link, once nftables is known to work in its namespaces."""
    reason = missing_requirement(need_nft=True)
    if reason is not None:
        pytest.skip(reason)
    try:
        link.check_nft()
    except LinkUnavailable as exc:
        pytest.skip(str(exc))
    return link


@pytest.fixture
def two_hosts(link, ros_env, tmp_path):
    """``two_hosts(mode, duration_s)`` starts a run; every process is gone after."""
    runs: list[TwoHostRun] = []

    def start(mode: str, duration_s: float) -> TwoHostRun:
        run = TwoHostRun(link, ros_env, tmp_path, f'run{len(runs) + 1}', mode, duration_s)
        runs.append(run)  # first: killed even if the start fails
        return run.start()

    try:
        yield start
    finally:
        for run in runs:  # before the namespaces go (the link fixture's finalizer)
            run.kill()


# ----------------------------------------------------------------------------- lockstep
def test_lockstep_y_step_across_two_hosts_equals_one_host(two_hosts, ros_env, tmp_path):
    one_stats = tmp_path / 'one_host_stats.json'
    t0 = time.monotonic()
    one = subprocess.run(
        [
            str(QUADFLOAT),
            'sim',
            *sim_args('lockstep', LOCKSTEP_S),
            '--stats',
            str(one_stats),
            '--timeout',
            str(RUN_TIMEOUT_S),
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT_S + 30.0,
        stdin=subprocess.DEVNULL,
    )
    one_wall_s = time.monotonic() - t0
    assert one.returncode == 0, one.stdout[-3000:] + one.stderr[-3000:]
    reference = json.loads(one_stats.read_text())

    res = two_hosts('lockstep', LOCKSTEP_S).finish()
    stats = completed(res, LOCKSTEP_S)
    assert stats['ticks'] == reference['ticks']
    # The samples and commands crossed the veth (not shared memory, not loopback).
    assert res.veth_plant['rx_bytes'] >= stats['ticks'] * MIN_COMMAND_BYTES, res.veth_plant
    assert res.veth_plant['tx_bytes'] >= stats['ticks'] * MIN_COMMAND_BYTES, res.veth_plant
    startup_race = [
        line.text
        for line in log_lines(res.plant_log, 'plant', 'deadline miss')
        if 't = 0.010 s' in line.text
    ]
    assert stats['final_state'] == reference['final_state'], (
        'two hosts ended on another state than one host'
        + (
            f' -- the known lockstep start-up race (deadline miss at t = 0.010 s): {startup_race}'
            if startup_race
            else ''
        )
        + f'\none host: {reference["final_state"]}\ntwo hosts: {stats["final_state"]}\n'
        + res.describe()
    )
    assert stats['deadline_misses'] == 0 and stats['stale_commands'] == 0, stats
    assert_safe(stats, res.plant_log)
    report(
        'lockstep',
        {
            'sim_s': LOCKSTEP_S,
            'ticks': stats['ticks'],
            'discovery_s': round(res.discovery_s, 2),
            'discovery_restarts': len(res.failed_discoveries),
            **({'discovery_failures': res.failed_discoveries} if res.failed_discoveries else {}),
            'one_host_wall_s': round(one_wall_s, 2),
            'two_hosts_wall_s': round(res.wall_s, 2),
            'plant_wall_s': round(stats['wall_time_s'], 2),
            'latency_median_ms': round(stats['latency_median_s'] * 1e3, 3),
            'latency_p99_ms': round(stats['latency_p99_s'] * 1e3, 3),
            'veth_rx_bytes_per_tick': round(res.veth_plant['rx_bytes'] / stats['ticks']),
            'veth_tx_bytes_per_tick': round(res.veth_plant['tx_bytes'] / stats['ticks']),
            'bit_identical': True,
        },
    )


# ----------------------------------------------------------------------------- faults
# 0 %: the same run over the whole link, the baseline of the figures (misses there come
# from the machine's load, not from the link).  The 5 % row of docs/two_hosts.md runs
# when the figures are collected ($QUADFLOAT_TWO_HOSTS_FIGURES): it asserts what 30 %
# asserts, less the misses that must show.
LOSS_PERCENTS = [0, 5, 30] if os.environ.get(FIGURES_ENV) else [0, 30]


@pytest.mark.parametrize('percent', LOSS_PERCENTS)
def test_realtime_run_over_a_lossy_link_counts_every_missed_command(
    lossy_link, two_hosts, percent
):
    run = two_hosts('realtime', REALTIME_S)
    # The loss starts once the plant is driven by the commands (two_hosts waits for it):
    # the link's faults are under test, not discovery.
    if percent:
        lossy_link.drop(percent)
    res = run.finish()
    stats = completed(res, REALTIME_S)
    ticks = stats['ticks']
    assert (res.dropped_packets > 0) == (percent > 0), res.dropped_packets
    # Ticks before the first command (the plant runs on the wall clock from its first
    # sample) are start-up, not misses; the probe saw the state move one tick after it.
    startup_ticks = res.probe.moved_ns // TICK_NS
    # A tick with no command stamped for it by its end is a deadline miss; every
    # answered tick has a latency sample, so no tick can go missing uncounted.
    unanswered = ticks - stats['latency_samples']
    assert stats['deadline_misses'] + startup_ticks >= unanswered, (
        f'{unanswered} of {ticks} ticks had no command within their window, but only '
        f'{stats["deadline_misses"]} deadline misses were counted (start-up: '
        f'{startup_ticks} ticks)\n{json.dumps(stats)}'
    )
    if percent >= 30:
        assert stats['deadline_misses'] > 0, stats  # a loss this heavy must show
    ages = assert_safe(stats, res.plant_log)
    report(
        f'loss_{percent}pct',
        {
            'sim_s': REALTIME_S,
            'ticks': ticks,
            'wall_s': round(res.wall_s, 2),
            'discovery_s': round(res.discovery_s, 2),
            'discovery_restarts': len(res.failed_discoveries),
            **({'discovery_failures': res.failed_discoveries} if res.failed_discoveries else {}),
            'dropped_packets': res.dropped_packets,
            'deadline_misses': stats['deadline_misses'],
            'rejected_commands': stats['rejected_commands'],
            'stale_commands': stats['stale_commands'],
            'ticks_without_on_time_command': unanswered,
            'startup_ticks': startup_ticks,
            'zero_thrust_holds': len(ages),
            'latency_median_ms': round(stats['latency_median_s'] * 1e3, 3),
            'latency_p99_ms': round(stats['latency_p99_s'] * 1e3, 3),
        },
    )


def largest_gap(stamps: list[int]) -> tuple[int, int]:
    """The two consecutive distinct stamps furthest apart (sorted)."""
    seq = sorted(set(stamps))
    assert len(seq) >= 2, seq
    return max(itertools.pairwise(seq), key=lambda pair: pair[1] - pair[0])


def test_realtime_link_cut_is_detected_on_both_sides_and_recovered(lossy_link, two_hosts):
    run = two_hosts('realtime', REALTIME_S)
    run.wait_probe(
        lambda p: p.cmds and p.cmds[-1][0] >= CUT_AT_S * 1e9,
        60.0,
        f'commands stamped {CUT_AT_S} s',
    )
    cut_wall_s = time.time()
    lossy_link.drop(100)
    time.sleep(CUT_S)  # the length of the fault itself, not a wait for a condition
    dropped = lossy_link.dropped_packets()
    restore_wall_s = time.time()  # the rule goes while clear() runs: from here on
    lossy_link.clear()
    res = run.finish()
    stats = completed(res, REALTIME_S)
    assert dropped > 0, 'the cut dropped nothing'

    # The cut in sim time: no sample reached the other side, so no command answers
    # the samples of the cut (best-effort sensor readers: lost samples stay lost).
    before_ns, after_ns = largest_gap([s for s, _ in res.probe.cmds])
    unanswered = (after_ns - before_ns) // TICK_NS - 1
    first_after_wall_s = min(w for s, w in res.probe.cmds if s == after_ns) / 1e9
    assert first_after_wall_s >= restore_wall_s, 'a command crossed the cut link'
    # Long enough for the held command to go stale (the premise of what follows).
    assert unanswered * TICK_NS / 1e9 > COMMAND_TIMEOUT_S, unanswered

    # The plant's side: the held command goes stale and the motors go to zero thrust
    # within one tick of plant.command_timeout_s (assert_safe), logged ...
    ages = assert_safe(stats, res.plant_log)
    holds = [
        line
        for line in log_lines(res.plant_log, 'plant', 'motors to zero thrust')
        if line.text.startswith('command is') and line.wall_s >= cut_wall_s
    ]
    assert holds, 'the plant did not set zero thrust during the cut\n' + res.describe()
    # ... and every tick of the cut is a counted deadline miss.
    assert stats['deadline_misses'] >= unanswered, (
        f'{unanswered} samples of the cut unanswered, {stats["deadline_misses"]} deadline '
        f'misses counted\n{json.dumps(stats)}'
    )

    # The controller's side: its sim time stood still (no /clock, no samples); the first
    # sample after the cut finds its pose older than controller.sensor_timeout_s.  (On a
    # loaded machine it may also report a gap of the lagging LiDAR path during the cut,
    # which can throttle the report after it: either counts.)
    gaps = [
        line
        for line in log_lines(res.graph_log, 'controller', 'no lidar/pose for')
        if line.wall_s >= cut_wall_s
    ]
    assert gaps, 'the controller did not report the pose gap\n' + res.describe()
    after = [line for line in gaps if line.wall_s >= restore_wall_s] or gaps
    gap_s = number_after(after[0].text, 'no lidar/pose for')
    assert gap_s > SENSOR_TIMEOUT_S, after[0].text

    # Recovered: commands answer the samples after the cut again, to the end.  (Commands
    # flow, not "the machine keeps up": a loaded machine may miss ticks.)
    end_ns = int(REALTIME_S * 1e9) - 100_000_000
    answered = {s for s, _ in res.probe.cmds if after_ns <= s <= end_ns}
    expected = (end_ns - after_ns) // TICK_NS + 1
    assert len(answered) >= expected // 4, (
        f'only {len(answered)} of {expected} samples after the cut answered\n' + res.describe()
    )
    report(
        'cut_1s',
        {
            'sim_s': REALTIME_S,
            'ticks': stats['ticks'],
            'wall_s': round(res.wall_s, 2),
            'discovery_s': round(res.discovery_s, 2),
            'discovery_restarts': len(res.failed_discoveries),
            **({'discovery_failures': res.failed_discoveries} if res.failed_discoveries else {}),
            'cut_wall_s': round(restore_wall_s - cut_wall_s, 3),
            'unanswered_samples': int(unanswered),
            'dropped_packets': dropped,
            'plant_detection_s': round(holds[0].wall_s - cut_wall_s, 3),
            'plant_stale_age_s': number_after(holds[0].text, 'command is'),
            'controller_gap_reported_s': gap_s,
            'controller_detection_after_restore_s': round(after[0].wall_s - restore_wall_s, 3),
            'recovery_s': round(first_after_wall_s - restore_wall_s, 3),
            'deadline_misses': stats['deadline_misses'],
            'rejected_commands': stats['rejected_commands'],
            'answered_after_cut': len(answered),
            'samples_after_cut': int(expected),
            'zero_thrust_holds': len(ages),
        },
    )
