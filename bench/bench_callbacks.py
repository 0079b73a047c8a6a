# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""CPU time of every callback and publish of a ``quadfloat sim`` run, per tick.

Run (in the checkout to measure, any revision with ``quadfloat sim --stats``)::

    .venv/bin/python bench/bench_callbacks.py sim --scenario hold --duration 60 \\
        --single-process --stats stats.json

It wraps ``Node.create_subscription``, ``Node.create_timer`` and ``Publisher.publish``
of rclpy before the command line starts the graph, times each call with the calling
thread's CPU clock (``time.thread_time``: a loaded machine preempts the thread, which
the wall clock would count), and prints, per node and topic, the calls and the CPU
microseconds per call and per control tick of the run (the plant's ``ticks``), sorted
by cost.  A publish is also inside its callback's figure.  What a callback costs
outside its Python body (the executor's dispatch, the middleware) is the run's CPU per
tick less their sum.  rclpy's own ``/clock`` subscriptions (``TimeSource``) are left
unwrapped, so that :mod:`quadfloat_ros.ros.sim_clock` still finds them.
"""

from __future__ import annotations

import collections
import json
import sys
import time
from typing import Any

_stats: dict[str, list[float]] = collections.defaultdict(lambda: [0, 0.0])


def _wrap(key: str, callback: Any) -> Any:
    entry = _stats[key]
    clock = time.thread_time

    def timed(*args: Any) -> Any:
        t = clock()
        try:
            return callback(*args)
        finally:
            entry[0] += 1
            entry[1] += clock() - t

    return timed


def _install() -> None:
    import rclpy.node
    import rclpy.publisher

    node_cls: Any = rclpy.node.Node
    pub_cls: Any = rclpy.publisher.Publisher
    create_subscription, create_timer, publish = (
        node_cls.create_subscription,
        node_cls.create_timer,
        pub_cls.publish,
    )

    def subscription(self, msg_type, topic, callback, *args, **kwargs):
        if type(getattr(callback, '__self__', None)).__name__ != 'TimeSource':
            callback = _wrap(f'sub {self.get_name()} {topic}', callback)
        return create_subscription(self, msg_type, topic, callback, *args, **kwargs)

    def timer(self, period, callback, *args, **kwargs):
        timed = _wrap(f'timer {self.get_name()} {period:g} s', callback)
        # No arguments: rclpy passes a TimerInfo to a callback that takes one.
        return create_timer(self, period, lambda: timed(), *args, **kwargs)

    def timed_publish(self, msg):
        entry = _stats[f'pub {self.topic_name}']
        t = time.thread_time()
        try:
            return publish(self, msg)
        finally:
            entry[0] += 1
            entry[1] += time.thread_time() - t

    node_cls.create_subscription = subscription
    node_cls.create_timer = timer
    pub_cls.publish = timed_publish


def main(argv: list[str]) -> int:
    if '--stats' not in argv:
        raise SystemExit('give quadfloat sim --stats FILE (the tick count comes from it)')
    _install()
    try:
        from quadfloat_ros.cli.main import main as cli_main
    except ImportError:  # a revision before the cli package
        from quadfloat_ros.cli import main as cli_main  # type: ignore[assignment]
    code = int(cli_main(argv) or 0)
    stats = json.loads(open(argv[argv.index('--stats') + 1]).read())
    ticks = stats['ticks']
    print(
        f'\n{ticks} ticks; the run: {1e6 * stats["wall_time_s"] / ticks:.0f} us wall, '
        f'{1e6 * stats["cpu_time_s"] / ticks:.0f} us CPU per tick\n'
    )
    print('| callback or publish | calls | CPU us / call | CPU us / tick |')
    print('|---|---|---|---|')
    inside = 0.0
    for key, (calls, cpu_s) in sorted(_stats.items(), key=lambda kv: -kv[1][1]):
        if calls == 0 or 1e6 * cpu_s / ticks < 0.05:
            continue
        if not key.startswith('pub'):
            inside += cpu_s
        print(f'| {key} | {calls:.0f} | {1e6 * cpu_s / calls:.1f} | {1e6 * cpu_s / ticks:.1f} |')
    print(f'\ncallbacks (publishes inside them included): {1e6 * inside / ticks:.0f} us per tick')
    return code


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
