# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The supervisor's failsafes in the whole graph (docs/supervisor.md): ``quadfloat sim`` runs.

Few runs, each checking several things:

* lockstep, recorded (the bag holds every topic from t = 0, so the checks are exact and
  deterministic): a 0.5 N m roll impulse (the paper's validation pulse, five times
  larger) trips ``tilt`` on the very sample that passes 0.3 rad; a y step that drives
  the hull past the pool wall (wall contact off) trips ``out_of_bounds`` within
  ``supervisor.bounds_timeout_s``; disarmed (no auto-arm), every command at the
  boundary is zero;
* real time, live: the plant stops the LiDAR, then the IMU (``fault_*_stop_at_s``):
  ``lidar_lost`` (position loop off), ``lidar_lost_motors_off`` and ``imu_stale`` trip
  within their timeouts, ``/diagnostics`` arrives at 1 Hz from every node with its keys
  and turns ERROR naming the cause, ``quadfloat status --once`` says so, and the
  services show the failsafe and the e-stop latching.
"""

import itertools
from pathlib import Path
import statistics
import subprocess
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rosprobe import RosHarness, record_sim
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger
import yaml

from quadfloat_ros.bag import open_bag
from quadfloat_ros.params import default_config_path, load_config
from quadfloat_ros.ros import qos
from quadfloat_ros.ros.diagnostics_pub import entry_from_msg
from quadfloat_ros.safety.diagnostics import ERROR, OK, WARN
from quadfloat_ros.safety.supervisor import tilt_from_quaternion

CFG = load_config()
SUP = CFG.supervisor
TICK_NS = int(round(1e9 / CFG.plant.control_rate_hz))
CLOCK_NS = int(round(1e9 / CFG.plant.clock_rate_hz))
QUADFLOAT = Path(sys.executable).with_name('quadfloat')
HEALTH_NODES = ('plant', 'imu_driver', 'lidar_driver', 'controller', 'mixer', 'scenario')

pytestmark = pytest.mark.slow


def _config(path: Path, changes: dict, node_params: dict | None = None) -> Path:
    """The default parameters file with ``{'section.key': value}`` changed, and
    node-specific parameters (``{'plant': {...}}``)."""
    doc = yaml.safe_load(default_config_path().read_text())
    params = doc['/**']['ros__parameters']
    for key, value in changes.items():
        section, name = key.split('.', 1)
        params[section][name] = value
    for node, values in (node_params or {}).items():
        doc[f'/**/{node}'] = {'ros__parameters': values}
    path.write_text(yaml.safe_dump(doc))
    return path


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _read(bag_path: Path) -> dict[str, list]:
    """Every message of the bag by topic, decoded."""
    out: dict[str, list] = {}
    with open_bag(bag_path) as bag:
        for m in bag.messages():
            out.setdefault(m.topic, []).append(bag.deserialize(m.data, m.msgtype))
    return out


def _level(status) -> int:
    """A DiagnosticStatus level: bytes from rclpy, an int from a bag."""
    level = status.level
    return level[0] if isinstance(level, bytes) else int(level)


def _values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _commands(msgs) -> list[tuple[int, list[float]]]:
    return [(_ns(m.header.stamp), [float(v) for v in m.effort]) for m in msgs]


def _record(tmp_path: Path, name: str, args: list[str], changes: dict) -> dict[str, list]:
    d = tmp_path / name
    d.mkdir()
    cfg = _config(d / 'cfg.yaml', changes)
    return _read(record_sim(d, *args, '--config', str(cfg)))


def test_roll_impulse_trips_tilt_on_the_crossing_sample(tmp_path):
    run = _record(
        tmp_path,
        'tilt',
        ['--scenario', 'roll-impulse', '--duration', '2.5'],
        {'scenario.impulse_roll_torque_n_m': 0.5},
    )
    tilts = [
        (_ns(m.header.stamp), tilt_from_quaternion(*(getattr(m.orientation, k) for k in 'xyzw')))
        for m in run['/imu/data']
    ]
    crossing = next(t for t, tilt in tilts if tilt > SUP.max_tilt_rad)
    commands = _commands(run['/motors/thrust_cmd'])
    assert len(commands) >= 200
    before = [effort for t, effort in commands if t < crossing]
    after = [effort for t, effort in commands if t >= crossing]
    # Armed from tick 0 (auto-arm): the open-loop pulse reached the motors, and the
    # command answering the very sample past 0.3 rad is already zero, as every later one.
    assert commands[0][0] == 0 and all(sum(e) > 0 for e in before), before[:3]
    assert after and all(e == [0.0] * 4 for e in after)
    tripped = next(s for s in run['/supervisor/state'] if _values(s)['trips.tilt'] != '0')
    values = _values(tripped)
    assert tripped.level == ERROR
    assert values['state'] == 'failsafe(tilt)' and values['last_trip_cause'] == 'tilt'
    assert int(round(float(values['last_trip_time_s']) * 1e9)) == crossing
    assert f'> supervisor.max_tilt_rad = {SUP.max_tilt_rad} rad' in tripped.message
    # Latched: later trips (the tumbling hull loses the LiDAR) are counted, the state
    # keeps naming the tilt.
    final = _values(run['/supervisor/state'][-1])
    assert final['state'] == 'failsafe(tilt)' and final['trips.tilt'] == '1'
    # The boundary said it was ready before anything else happened.
    assert [m.data for m in run['/boundary/ready']] == [True]


def test_leaving_the_pool_trips_out_of_bounds_and_disarmed_sends_zero(tmp_path):
    start_y, target_y = 0.55, 0.7
    run = _record(
        tmp_path,
        'bounds',
        ['--scenario', 'y-step', '--duration', '3.5'],
        {
            'scenario.y_step_time_s': 0.1,
            'scenario.y_step_size_m': target_y,
            'environment.start_y_m': start_y,
            'environment.wall_contact': False,
        },
    )
    states = run['/supervisor/state']
    tripped = next(s for s in states if _values(s)['state'] == 'failsafe(out_of_bounds)')
    assert tripped.level == ERROR and 'past the pool wall' in tripped.message
    t_trip = int(round(float(_values(tripped)['last_trip_time_s']) * 1e9))
    # The ground truth: the hull (vehicle.hull_radius_m) past the wall by the margin
    # bounds_timeout_s before the trip (the estimate's noise is a few mm), and not
    # much longer before.
    radius = 0.5 * CFG.environment.pool_diameter_m
    hull = CFG.vehicle.hull_radius_m

    def clearance(t_ns):
        m = next(m for m in run['/sim/ground_truth'] if _ns(m.header.stamp) >= t_ns)
        p = m.pose.pose.position
        return radius - (p.x**2 + p.y**2) ** 0.5 - hull

    timeout_ns = int(round(SUP.bounds_timeout_s * 1e9))
    assert clearance(0) > 0
    assert clearance(t_trip - timeout_ns) < -SUP.bounds_margin_m + 0.005
    assert clearance(t_trip - timeout_ns - 60_000_000) > -SUP.bounds_margin_m - 0.005
    commands = _commands(run['/motors/thrust_cmd'])
    assert any(sum(e) > 0 for t, e in commands if t < t_trip)
    assert all(e == [0.0] * 4 for t, e in commands if t >= t_trip)

    # Disarmed (no auto-arm): whatever the controller asks, the boundary gets zero.
    idle = _record(
        tmp_path,
        'disarmed',
        ['--scenario', 'y-step', '--duration', '1.5'],
        {'supervisor.auto_arm': False, 'scenario.y_step_time_s': 0.5},
    )
    asked = [m.wrench.force.z for m in idle['/cmd_wrench']]
    assert len(asked) >= 150 and min(asked) > 0
    sent = _commands(idle['/motors/thrust_cmd'])
    assert len(sent) == len(asked) and all(e == [0.0] * 4 for _, e in sent)
    last = idle['/supervisor/state'][-1]
    assert _values(last)['state'] == 'disarmed' and _values(last)['prearm'] == 'ok'
    assert last.level == OK and last.message == 'disarmed: ready to arm'


class _Live:
    """A probe on the running graph's domain: every state, array, command; services."""

    def __init__(self, ros: RosHarness) -> None:
        self.ros = ros
        self.states = ros.listen(DiagnosticStatus, 'supervisor/state', qos.LATCHED)
        self.commands = ros.listen(JointState, 'motors/thrust_cmd', qos.COMMAND)
        self.arrays: list[tuple[float, list]] = []
        ros.probe.create_subscription(
            DiagnosticArray,
            '/diagnostics',
            lambda m: self.arrays.append(
                (time.monotonic(), [entry_from_msg(s) for s in m.status])
            ),
            qos.DIAGNOSTICS,
        )
        self.clients: dict[str, Any] = {
            'arm': ros.probe.create_client(SetBool, 'arm'),
            'estop': ros.probe.create_client(Trigger, 'estop'),
            'reset_estop': ros.probe.create_client(Trigger, 'reset_estop'),
        }

    def state(self, label: str, timeout_s: float = 30.0) -> DiagnosticStatus:
        assert self.ros.spin_until(
            lambda: any(_values(s)['state'] == label for s in self.states), timeout_s
        ), f'no {label}; states: {[_values(s)["state"] for s in self.states]}'
        return next(s for s in self.states if _values(s)['state'] == label)

    def trip(self, cause: str, timeout_s: float = 30.0) -> float:
        """Sim time [s] of the first trip of ``cause``."""
        assert self.ros.spin_until(
            lambda: any(_values(s)[f'trips.{cause}'] != '0' for s in self.states), timeout_s
        ), f'no {cause} trip'
        s = next(s for s in self.states if _values(s)[f'trips.{cause}'] != '0')
        assert _values(s)['last_trip_cause'] == cause
        return float(_values(s)['last_trip_time_s'])

    def call(self, name: str, data: bool | None = None):
        client = self.clients[name]
        assert self.ros.spin_until(client.service_is_ready), f'no {name} service'
        request = client.srv_type.Request()
        if data is not None:
            request.data = data
        future = client.call_async(request)
        assert self.ros.spin_until(future.done), f'no answer from {name}'
        return future.result()

    def entries(self, name: str) -> list:
        return [(t, e) for t, es in self.arrays for e in es if e.name == name]


def test_sensor_faults_in_real_time_trip_show_in_diagnostics_and_latch(
    domain_id, ros_env, tmp_path
):
    # Far enough apart that the probe (matched late on a loaded machine: the latched
    # state then shows only the newest) and the 1 Hz arrays see each phase.
    lidar_stop_s, imu_stop_s, duration_s = 3.0, 7.5, 12.0
    cfg = _config(
        tmp_path / 'cfg.yaml',
        {},
        {'plant': {'fault_lidar_stop_at_s': lidar_stop_s, 'fault_imu_stop_at_s': imu_stop_s}},
    )
    ros = RosHarness(domain_id)
    live = _Live(ros)
    cmd = [
        str(QUADFLOAT),
        'sim',
        '--scenario',
        'hold',
        '--mode',
        'realtime',
        '--duration',
        str(duration_s),
        '--single-process',
        '--config',
        str(cfg),
        '--timeout',
        '90',
    ]
    log = open(tmp_path / 'sim.out', 'w')
    sim = subprocess.Popen(cmd, env=ros_env, stdout=log, stderr=subprocess.STDOUT)
    try:
        # Auto-armed (seen in the first state the probe gets, or a later one).
        assert ros.spin_until(
            lambda: any(_values(s)['armed_since_s'] != 'none' for s in live.states), 60.0
        ), [_values(s)['state'] for s in live.states]
        # LiDAR stopped: position loop off after lidar_timeout_s (WARN), motors off after
        # lidar_motors_off_timeout_s (ERROR).  The supervisor steps on sim time, which
        # other nodes see at /clock's rate: a trip may come one /clock period late.
        late = (CLOCK_NS + TICK_NS) / 1e9
        lost = live.trip('lidar_lost')
        last_range = lidar_stop_s - 1.0 / CFG.lidar.rate_hz
        assert SUP.lidar_timeout_s < lost - last_range <= SUP.lidar_timeout_s + late + 0.04
        position_off = live.state('failsafe(lidar_lost)')
        assert _level(position_off) == WARN and 'position loop off' in position_off.message
        off = live.trip('lidar_lost_motors_off')
        assert SUP.lidar_motors_off_timeout_s < off - last_range
        assert off - last_range <= SUP.lidar_motors_off_timeout_s + late + 0.04
        motors_off = live.state('failsafe(lidar_lost_motors_off)')
        assert _level(motors_off) == ERROR
        # quadfloat status against the running graph: ERROR, naming the cause (the
        # e-stop below comes only after it printed).
        status = subprocess.Popen(
            [str(QUADFLOAT), 'status', '--once', '--timeout', '20'],
            env=ros_env,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert ros.spin_until(lambda: status.poll() is not None, 40)
        screen, _ = status.communicate()
        assert status.returncode == 1, screen
        assert 'ERROR  /mixer: supervisor: failsafe(lidar_lost_motors_off)' in screen, screen
        assert 'ERROR  /lidar_driver: health: rate_in_hz.lidar/front/range = 0 Hz' in screen
        assert 'lidar_lost_motors_off 1' in screen, screen
        # IMU stopped: imu_stale after imu_timeout_s (counted; the state keeps the
        # first motors-off cause).
        stale = live.trip('imu_stale')
        last_imu = imu_stop_s - TICK_NS / 1e9
        assert SUP.imu_timeout_s < stale - last_imu <= SUP.imu_timeout_s + late
        # Latched: no re-arm without a disarm; the e-stop latches through arm and
        # disarm until reset; then arming is refused for the stale IMU.
        response = live.call('arm', True)
        assert not response.success
        assert 'failsafe(lidar_lost_motors_off) latched: disarm, then arm' in response.message
        assert live.call('estop').success
        live.state('estop')
        response = live.call('arm', True)
        assert not response.success and 'e-stop latched' in response.message
        assert live.call('arm', False).success
        response = live.call('arm', True)
        assert not response.success and 'e-stop latched' in response.message
        assert live.call('reset_estop').success
        response = live.call('arm', True)
        assert not response.success and response.message.startswith(
            'arming refused: IMU: no sample for'
        ), response.message
        assert ros.spin_until(lambda: sim.poll() is not None, 60)
    finally:
        if sim.poll() is None:
            sim.kill()
        sim.wait(30)
        log.close()
        output = (tmp_path / 'sim.out').read_text()
        ros.close()
    assert sim.returncode == 0, output[-3000:]
    # After the motors-off trip every command reaching the boundary is zero.
    commands = _commands(live.commands)
    assert any(sum(e) > 0 for t, e in commands if t < lidar_stop_s * 1e9)
    assert all(e == [0.0] * 4 for t, e in commands if t >= off * 1e9)

    # /diagnostics: every node at 1 Hz (of wall time), with its keys.
    for node in HEALTH_NODES:
        seen = live.entries(f'/{node}: health')
        assert len(seen) >= 4, (node, len(seen))
        gaps = [b[0] - a[0] for a, b in itertools.pairwise(seen)]
        assert 0.8 <= statistics.median(gaps) <= 1.25, (node, gaps)
        keys = seen[-1][1].as_dict()
        assert 'sim_time_s' in keys, (node, keys)
    keys = {node: live.entries(f'/{node}: health')[-1][1].as_dict() for node in HEALTH_NODES}
    for node, key in (
        ('plant', 'rate_out_hz.imu/raw'),
        ('plant', 'rate_in_hz.motors/thrust_cmd'),
        ('plant', 'deadline_misses_per_s'),
        ('plant', 'commands_clamped_total'),
        ('imu_driver', 'dropped_nonfinite_total'),
        ('lidar_driver', 'estimates_invalid_per_s'),
        ('controller', 'pose_stale_total'),
        ('controller', 'rate_out_hz.cmd_wrench'),
        ('mixer', 'wrenches_rejected_total'),
        ('mixer', 'rate_out_hz.motors/thrust_cmd'),
    ):
        assert key in keys[node], (node, key, sorted(keys[node]))
    supervisor = live.entries('/mixer: supervisor')
    assert len(supervisor) >= 4
    # Before the first trip an armed entry is OK; armed shows in one when the probe's
    # /diagnostics (volatile, 1 Hz) matched a second or more before the LiDAR stopped
    # (on a loaded machine discovery can take longer than the armed phase lasts).
    before_trip = [e for _, e in supervisor if e.value('last_trip_cause') == 'none']
    armed = [e for e in before_trip if e.value('state') == 'armed']
    assert all(e.level == OK and e.message == 'armed' for e in armed), [e.message for e in armed]
    first_seen_s = float(live.entries('/mixer: health')[0][1].value('sim_time_s'))
    if first_seen_s < lidar_stop_s - 1.0:
        assert armed, (first_seen_s, [e.message for e in before_trip])
    # The faults show as ERROR, naming the cause.
    errors = [e for _, e in supervisor if e.level == ERROR]
    assert any('failsafe(lidar_lost_motors_off)' in e.message for e in errors)
    lidar = [e for _, e in live.entries('/lidar_driver: health') if e.level == ERROR]
    assert any('rate_in_hz.lidar/front/range = 0 Hz' in e.message for e in lidar)
    imu = [e for _, e in live.entries('/imu_driver: health') if e.level == ERROR]
    assert any('rate_in_hz.imu/raw = 0 Hz' in e.message for e in imu)
