# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Does the live view slow the graph?  Real-time factor without and with a client.

Run: ``.venv/bin/python bench/bench_view.py [--rounds 5] [--duration 20]
[--single-process]``.

Each round runs the same lockstep ``quadfloat sim`` (y step, ``--duration`` sim
seconds, one process per node unless ``--single-process``) three times, in turn:

* ``no view``: the graph alone;
* ``view, no client``: a ``quadfloat view`` process subscribed to every topic, nobody
  connected;
* ``view + client``: the same, with a WebSocket client (``view/client.py``) connected
  and subscribed to every channel (every topic, the scene, the transforms), reading
  every frame in a thread of its own, as the Foxglove app would.

The real-time factor of a run is the plant's own ``sim_time_s / wall_time_s``
(``--stats``).  Rounds interleave the three, so a change of the machine's load touches
all of them alike; printed (markdown): the median per case, its ratio to ``no view``,
and what the client received.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from quadfloat_ros.ros.domains import claim_domain  # noqa: E402
from quadfloat_ros.ros.types import GRAPH_TOPICS  # noqa: E402
from quadfloat_ros.view.client import FoxgloveClient  # noqa: E402

CASES = ('no view', 'view, no client', 'view + client')


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def _quadfloat(*args: str) -> list[str]:
    return [sys.executable, '-m', 'quadfloat_ros.cli.main', *args]


class _Reader:
    """A connected client reading every frame until stopped; counts messages by topic."""

    def __init__(self, port: int) -> None:
        self.client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout_s=60)
        # Every channel the view offers at start (the graph's topics, the scene, the
        # transforms), so each run's client subscribes the same set.
        topics = ['/' + t for t in GRAPH_TOPICS] + ['/clock', '/view/scene', '/view/transforms']
        self.client.wait_for_topics(topics, timeout_s=60)
        self.client.subscribe()
        self.counts: dict[str, int] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            msg = self.client.poll(0.1)
            if msg is not None:
                self.counts[msg.topic] = self.counts.get(msg.topic, 0) + 1

    def close(self) -> dict[str, int]:
        self._stop.set()
        self._thread.join()
        self.client.close()
        return self.counts


def run_once(
    case: str, duration: float, single: bool, env: dict[str, str], tmp: Path
) -> tuple[float, dict[str, int]]:
    """One sim run in ``case``; return its real-time factor and the client's counts."""
    view = reader = None
    counts: dict[str, int] = {}
    if case != 'no view':
        port = _free_port()
        view = subprocess.Popen(
            _quadfloat('view', '--port', str(port)),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        # Ready when its server answers (and, for a client, it is subscribed).
        probe = _Reader(port)
        if case == 'view + client':
            reader = probe
        else:
            probe.close()
    stats = tmp / f'stats_{time.monotonic_ns()}.json'
    try:
        args = ['sim', '--duration', str(duration), '--stats', str(stats), '--timeout', '600']
        subprocess.run(
            _quadfloat(*args, *(['--single-process'] if single else [])),
            env=env,
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    finally:
        if reader is not None:
            counts = reader.close()
        if view is not None:
            view.send_signal(signal.SIGINT)
            view.wait(timeout=30)
    data: dict[str, Any] = json.loads(stats.read_text())
    return float(data['sim_time_s']) / float(data['wall_time_s']), counts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=5)
    parser.add_argument('--duration', type=float, default=20.0, help='sim seconds per run')
    parser.add_argument('--single-process', action='store_true')
    args = parser.parse_args()
    domain, lock = claim_domain()
    rtf: dict[str, list[float]] = {c: [] for c in CASES}
    received: list[dict[str, int]] = []
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=str(Path(tmp) / 'log'))
        try:
            for r in range(args.rounds):
                for case in CASES:
                    value, counts = run_once(
                        case, args.duration, args.single_process, env, Path(tmp)
                    )
                    rtf[case].append(value)
                    if counts:
                        received.append(counts)
                    print(f'round {r + 1} {case}: {value:.2f}x', file=sys.stderr, flush=True)
        finally:
            lock.close()
    base = statistics.median(rtf['no view'])
    mode = 'one process' if args.single_process else 'one process per node'
    print(
        f'lockstep y step, {args.duration:g} s sim time, {mode}, {args.rounds} rounds '
        f'(cases interleaved)\n'
    )
    print('| case | real-time factor, median | min - max | ratio to no view |')
    print('|---|---|---|---|')
    for case in CASES:
        values = rtf[case]
        print(
            f'| {case} | {statistics.median(values):.2f}x | {min(values):.2f} - '
            f'{max(values):.2f} | {statistics.median(values) / base:.3f} |'
        )
    if received:
        every = sorted({t for c in received for t in c})
        per_run = {t: statistics.median(c.get(t, 0) for c in received) for t in every}
        ticks = int(round(args.duration * 100))
        print(
            f'\nThe client received per run (median; {ticks} control ticks): '
            + ', '.join(f'{t} {n:.0f}' for t, n in sorted(per_run.items()))
        )
    return 0


if __name__ == '__main__':
    sys.exit(main())
