# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Topic-level test helpers: an isolated rclpy context and a probe node.

Every test gets its own :class:`rclpy.Context` on its own ``ROS_DOMAIN_ID``; nodes
under test and the probe share one executor; :meth:`RosHarness.spin_until` spins until
a condition holds or a deadline passes (never a bare sleep).
"""

from __future__ import annotations

import collections
from collections.abc import Callable, Sequence
import os
from pathlib import Path
import subprocess
import sys
import time
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from quadfloat_ros.params import default_config_path


class RosHarness:
    """Nodes under test and a probe, in a context of their own."""

    def __init__(self, domain_id: int) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []
        self.probe = self.add(Node('probe', context=self.context))
        self.received: dict[str, list[Any]] = collections.defaultdict(list)
        self.publishers: dict[str, Any] = {}

    def add(self, node: Node) -> Node:
        """Put a node on the harness executor."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(
        self,
        cls: type,
        params: dict[str, Any] | None = None,
        namespace: str | None = None,
        sim_time: bool = True,
    ) -> Node:
        """Build a node of ``cls`` with the default config file and ``params``."""
        cli = ['--ros-args', '--params-file', str(default_config_path())]
        overrides = [Parameter(k, value=v) for k, v in (params or {}).items()]
        if sim_time:
            overrides.append(Parameter('use_sim_time', value=True))
        node = cls(
            context=self.context,
            cli_args=cli,
            parameter_overrides=overrides,
            **({'namespace': namespace} if namespace else {}),
        )
        return self.add(node)

    def listen(self, msg_type: type, topic: str, qos: Any) -> list[Any]:
        """Record every message on ``topic``; return the (live) list."""
        self.probe.create_subscription(
            msg_type, topic, lambda m: self.received[topic].append(m), qos
        )
        return self.received[topic]

    def publisher(self, msg_type: type, topic: str, qos: Any) -> Any:
        """A probe publisher on ``topic``."""
        pub = self.probe.create_publisher(msg_type, topic, qos)
        self.publishers[topic] = pub
        return pub

    def spin_until(self, condition: Callable[[], bool], timeout_s: float = 10.0) -> bool:
        """Spin until ``condition()`` is true or the deadline passes; return it."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def call(self, send: Callable[[], Any], timeout_s: float = 30.0, resend_s: float = 2.0) -> Any:
        """The answer of a service call made by ``send()`` (which returns its future),
        sending it again every ``resend_s`` until one is answered or ``timeout_s`` passes.

        For requests that may be repeated (a get, a describe, a set to one value).  A
        client can see a server before the server has matched the client's answer
        reader; rmw_fastrtps then waits 100 ms for it and drops the answer (ros2/rmw_fastrtps
        pull requests 390 and 467), which a just-started node on a busy machine can meet.
        """
        futures = [send()]
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            done = next((f for f in futures if f.done()), None)
            if done is not None:
                return done.result()
            if self.spin_until(lambda: any(f.done() for f in futures), resend_s):
                continue
            futures.append(send())
        raise AssertionError(f'no answer to the service call within {timeout_s} s')

    def wait_for_subscribers(self, topic: str, count: int = 1, timeout_s: float = 10.0) -> None:
        """Spin until the probe publisher on ``topic`` sees ``count`` subscribers."""
        pub = self.publishers[topic]
        assert self.spin_until(lambda: pub.get_subscription_count() >= count, timeout_s), (
            f'no subscriber on {topic} within {timeout_s} s'
        )

    def arm_when_ready(self, alive: Callable[[], bool], timeout_s: float = 30.0) -> float | None:
        """Call the mixer's ``arm`` service (``data: true``) until it accepts, as a user
        would once the pre-arm checks pass (a bridge forces auto-arm off).

        :param alive: false once there is no point asking (the graph's process ended).
        :return: the ``time.monotonic()`` it accepted at; None if ``alive()`` turned
            false or ``timeout_s`` passed first.
        """
        from std_srvs.srv import SetBool

        client = self.probe.create_client(SetBool, 'arm')
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and alive():
            if self.spin_until(client.service_is_ready, 0.5):
                future = client.call_async(SetBool.Request(data=True))
                if self.spin_until(future.done, 2.0) and future.result().success:
                    return time.monotonic()
                self.spin_until(lambda: False, 0.2)
        return None

    def close(self) -> None:
        """Destroy every node and shut the context down."""
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)


# What a clean end never prints (a run's nodes write to its stdout/stderr).
UNCLEAN = (
    'Traceback',
    'FATAL',
    "publisher's context is invalid",
    'Exception in',
    'terminate called',
    'Segmentation fault',
    'Failed to publish log message',
)


def unclean_markers(text: str) -> list[str]:
    """The markers of an unclean end found in ``text`` (empty: a clean end)."""
    return [marker for marker in UNCLEAN if marker in text]


def thrust_cdr(t_ns: int, thrusts: Sequence[float]) -> bytes:
    """motors/thrust_cmd as CDR from rosbags' own encoder.

    (rclpy's ``serialize_message`` pads a JointState's double arrays to 8 bytes where a
    live Fast DDS publisher does not; rosbags reads the latter and rejects the former's
    size, so a test bag must not depend on that difference.)
    """
    import numpy as np

    from quadfloat_ros.bag import kilted_typestore

    ts = kilted_typestore()
    t = ts.types
    ns_per_s = 1_000_000_000
    msg = t['sensor_msgs/msg/JointState'](
        header=t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=t_ns // ns_per_s, nanosec=t_ns % ns_per_s),
            frame_id='',
        ),
        name=['motor_1', 'motor_2', 'motor_3', 'motor_4'],
        position=np.zeros(0),
        velocity=np.zeros(0),
        effort=np.asarray(thrusts, dtype=np.float64),
    )
    return bytes(ts.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


def record_sim(directory: Path, *args: str) -> Path:
    """Record one one-process ``quadfloat sim`` run (``args``) into ``directory/bag``.

    The run gets a domain and a log directory of its own; a failed run fails the test
    with the end of its stderr.
    """
    from quadfloat_ros.ros.domains import claim_domain

    domain, lock = claim_domain()
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOG_DIR=str(directory / 'log'))
        done = subprocess.run(
            [
                sys.executable,
                '-m',
                'quadfloat_ros.cli.main',
                'sim',
                *args,
                '--single-process',
                '--record',
                str(directory / 'bag'),
                '--timeout',
                '150',
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=200,
        )
    finally:
        lock.close()
    assert done.returncode == 0, done.stderr[-3000:]
    return directory / 'bag'
