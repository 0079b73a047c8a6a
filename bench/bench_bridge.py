# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Latency and CPU of the Teensy bridge over a pty, against the host-built firmware.

Run: ``.venv/bin/python bench/bench_bridge.py [--duration 30] [--no-write]``.

The emulator (``quadfloat_ros/bridge/emulator.py``: the firmware logic compiled with
g++, the plant model behind it) sends IMU at 100 Hz and LiDAR at 33 Hz; the bridge runs
as its own process (``quadfloat node teensy_bridge``, the production executable, default
EventsExecutor); this script publishes ``motors/thrust_cmd`` at 100 Hz with the
supervisor's motors enabled, and reads ``imu/raw``.  Measured:

* **frame received -> topic published**: in the bridge, from the ``read()`` that
  completed a frame to the return of ``publish()`` (the node's ``stats_path``);
* **command received -> frame written**: from the entry of the ``motors/thrust_cmd``
  callback to the return of the ``write()`` of its MOTOR_COMMAND frame;
* **sample -> topic at the subscriber**: the Teensy's stamp (mapped to host time)
  to the arrival of the ``imu/raw`` message in this process (the whole path: the
  firmware's loop, the pty, the bridge, DDS; its constant part includes the
  unobservable one-way delay floor of the clock map);
* **bridge CPU**: user + system time of the bridge process (``/proc/PID/stat``) over
  the measured window, % of one core.

Targets (docs/bridge.md): <= 1 ms median and <= 3 ms p99 for the first two, <= 15 % CPU.
Results are printed and written into the ``## Teensy bridge`` section of
``docs/benchmarks.md`` (other sections are left as they are).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import re
import signal
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

DOCS = ROOT / 'docs' / 'benchmarks.md'
SECTION = '## Teensy bridge'
TICKS_PER_S = os.sysconf('SC_CLK_TCK')


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS_PER_S


def pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, int(round(q * len(ordered))) - 1))]


def run(duration_s: float, warmup_s: float, rt_priority: int = 0) -> dict[str, float | int | str]:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Bool

    from quadfloat_ros.bridge.emulator import Emulator, build_firmware
    from quadfloat_ros.params import load_config
    from quadfloat_ros.ros import messages, qos
    from quadfloat_ros.ros.domains import claim_domain

    domain, lock = claim_domain()
    tmp = Path(tempfile.mkdtemp(prefix='bench_bridge_'))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=str(tmp / 'log'))
    emu = Emulator(load_config(), build_firmware()).start()
    stats_file = tmp / 'bridge.json'
    quadfloat = Path(sys.executable).with_name('quadfloat')
    # SCHED_FIFO (chrt): what the vehicle's bridge should run with (docs/bridge.md).
    rt = ['chrt', '-f', str(rt_priority)] if rt_priority > 0 else []
    proc = subprocess.Popen(
        [*rt, str(quadfloat), 'node', 'teensy_bridge', '--ros-args', '-p',
         f'teensy.port:={emu.device}', '-p', f'stats_path:={stats_file}',
         '-p', 'autostart:=true'],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('bench_bridge', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    arrivals: list[float] = []
    measuring = [False]

    def on_imu(data: bytes) -> None:
        if measuring[0]:
            stamp = messages.stamp_from_cdr(data)
            if stamp is not None:
                arrivals.append((time.time_ns() - stamp) / 1e6)

    node.create_subscription(Imu, 'imu/raw', on_imu, qos.SENSOR_SUB, raw=True)
    cmd = node.create_publisher(JointState, 'motors/thrust_cmd', qos.COMMAND)
    cmd_out = messages.thrust_cmd_writer()  # the mixer's own encoder
    # A managed node (autostart: configure, activate); arm once it is active (activation
    # itself never arms), as the mixer's latched motors/armed would.
    ready: list[bool] = []
    node.create_subscription(Bool, 'boundary/ready', lambda m: ready.append(m.data), qos.LATCHED)
    armed = node.create_publisher(Bool, 'motors/armed', qos.LATCHED)
    deadline = time.monotonic() + 30.0
    while not (ready and ready[-1]) and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    if not (ready and ready[-1]):
        raise RuntimeError('the bridge did not become active within 30 s')
    armed.publish(Bool(data=True))
    try:
        period = 0.01  # 100 Hz commands
        start = time.monotonic()
        next_t = start
        cpu0 = wall0 = None
        while time.monotonic() - start < warmup_s + duration_s:
            if cpu0 is None and time.monotonic() - start >= warmup_s:
                cpu0, wall0 = cpu_s(proc.pid), time.monotonic()
                measuring[0] = True
            cmd.publish(cmd_out.write(time.time_ns(), (0.5, 0.5, 0.5, 0.5)))
            next_t += period
            while True:
                left = next_t - time.monotonic()
                if left <= 0:
                    break
                ex.spin_once(timeout_sec=left)
        assert cpu0 is not None and wall0 is not None
        cpu = (cpu_s(proc.pid) - cpu0) / (time.monotonic() - wall0) * 100.0
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(20)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        fw = emu.stop()
        lock.close()
    bridge = json.loads(stats_file.read_text())
    # The node's latencies cover the whole run; the warm-up (process start) is a small
    # part of it, and includes only the first samples.
    return {
        'duration_s': duration_s,
        'scheduling': f'SCHED_FIFO {rt_priority}' if rt_priority > 0 else 'default (CFS)',
        'publish_median_ms': bridge['publish_latency_median_ms'],
        'publish_p99_ms': bridge['publish_latency_p99_ms'],
        'publish_samples': bridge['publish_latency_samples'],
        'command_median_ms': bridge['command_latency_median_ms'],
        'command_p99_ms': bridge['command_latency_p99_ms'],
        'command_samples': bridge['command_latency_samples'],
        'end_to_end_median_ms': pct(arrivals, 0.5),
        'end_to_end_p99_ms': pct(arrivals, 0.99),
        'end_to_end_samples': len(arrivals),
        'cpu_pct': cpu,
        'frame_errors': bridge['errors'],
        'frames_lost': bridge['frames_lost'],
        'commands_at_firmware': fw['firmware'].get('commands_valid', 0),
        'clock_drift_ppm': bridge['clock_drift_ppm'],
    }


def table(r: dict[str, float | int | str], load: tuple[float, float]) -> str:
    def ok(value: float, target: float) -> str:
        return 'met' if value <= target else 'missed'

    pm, pp = float(r['publish_median_ms']), float(r['publish_p99_ms'])
    cm, cp = float(r['command_median_ms']), float(r['command_p99_ms'])
    cpu = float(r['cpu_pct'])
    return '\n'.join(
        [
            f'Bridge scheduling: {r["scheduling"]}; load average (1 min) of the machine '
            f'{load[0]:.1f} before the run, {load[1]:.1f} after it (2 cores).',
            '',
            '| path | median | p99 | samples | target | |',
            '|---|---|---|---|---|---|',
            f'| frame received -> `imu/raw`/`lidar/*` published (in the bridge) | {pm:.3f} ms '
            f'| {pp:.3f} ms | {r["publish_samples"]} | 1 / 3 ms | {ok(pm, 1)} / {ok(pp, 3)} |',
            f'| `motors/thrust_cmd` received -> MOTOR_COMMAND written | {cm:.3f} ms '
            f'| {cp:.3f} ms | {r["command_samples"]} | 1 / 3 ms | {ok(cm, 1)} / {ok(cp, 3)} |',
            f'| Teensy sample stamp -> `imu/raw` at a subscriber (whole path, for scale) '
            f'| {float(r["end_to_end_median_ms"]):.3f} ms '
            f'| {float(r["end_to_end_p99_ms"]):.3f} ms | {r["end_to_end_samples"]} | - | |',
            f'| bridge process CPU (user + system), % of one core | {cpu:.1f} % | | '
            f'{r["duration_s"]:g} s | 15 % | {ok(cpu, 15)} |',
            '',
            f'Frame errors {r["frame_errors"]}, frames lost {r["frames_lost"]}, commands '
            f'reaching the firmware {r["commands_at_firmware"]}, clock drift estimate '
            f'{float(r["clock_drift_ppm"]):.2f} ppm (the emulator runs on the host clock: '
            'the true drift is 0).',
        ]
    )


def write_section(text: str) -> None:
    doc = DOCS.read_text() if DOCS.exists() else '# Benchmarks\n'
    body = (
        f'{SECTION}\n\n'
        'Reproduce: `.venv/bin/python bench/bench_bridge.py` (30 s at 100 Hz IMU, 33 Hz '
        'LiDAR, 100 Hz commands, over a pty against the host-built firmware; the bridge '
        'is the `quadfloat node teensy_bridge` process, run once with default scheduling '
        'and once under `chrt -f 10`, SCHED_FIFO, as the vehicle should run it). '
        f'Machine: {platform.machine()}, {os.cpu_count()} cores, Python '
        f'{platform.python_version()}, shared with other work (its load is given).\n\n'
        + text
        + "\n\nUnder default scheduling the p99 is the machine's: on a loaded machine the "
        'bridge waits for a core (runs at a load average of 15 missed the 3 ms p99, by up '
        'to 60 ms); under SCHED_FIFO it does not wait, whatever the load. The vehicle runs '
        'the bridge under `chrt -f 10` ([bridge.md](bridge.md)).\n'
    )
    pattern = re.compile(rf'^{re.escape(SECTION)}\n.*?(?=^## |\Z)', re.S | re.M)
    doc = pattern.sub(body + '\n', doc) if pattern.search(doc) else doc.rstrip() + '\n\n' + body
    DOCS.write_text(doc)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=30.0, help='measured seconds')
    parser.add_argument('--warmup', type=float, default=5.0, help='seconds before measuring')
    parser.add_argument('--no-write', action='store_true', help='do not update the docs')
    parser.add_argument(
        '--rt-priority',
        type=int,
        nargs='+',
        default=[0, 10],
        metavar='N',
        help='runs with the bridge at each SCHED_FIFO priority (0: default scheduling; '
        'default: 0 then 10)',
    )
    args = parser.parse_args()
    texts = []
    for prio in args.rt_priority:
        load_before = os.getloadavg()[0]
        result = run(args.duration, args.warmup, prio)
        texts.append(table(result, (load_before, os.getloadavg()[0])))
    text = '\n\n'.join(texts)
    print(text)
    if not args.no_write:
        write_section(text)
        print(f'wrote the {SECTION!r} section of {DOCS.relative_to(ROOT)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
