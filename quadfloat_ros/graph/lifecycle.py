# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bring the graph's managed (lifecycle) nodes up: ``quadfloat sim``'s lifecycle manager.

For each node with startup transitions (:data:`~quadfloat_ros.graph.description.
LIFECYCLE_STARTUP`: the Teensy bridge's configure, then activate), call its
``lifecycle_msgs/srv/ChangeState`` service (``<namespace>/<node>/change_state``, which
rclpy's LifecycleNode offers) with each transition in turn, once the service is there.
A transition that fails (the node logged why: a missing device, another protocol
version) or a node that dies or never offers the service stops the bring-up, and
``quadfloat sim`` stops the graph.  What nav2's lifecycle_manager does with
``autostart``; ours because the pip stack has neither nav2 nor ``ros2 lifecycle``.  The
launch file does the same with launch_ros' ChangeState events.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import time

from quadfloat_ros.graph.description import TRANSITION_GOALS, NodeLaunch

__all__ = ['drive_transitions', 'SERVICE_TIMEOUT_S', 'TRANSITION_TIMEOUT_S']

#: Wall seconds a node's process may take to offer its change_state service.
SERVICE_TIMEOUT_S = 60.0
#: Wall seconds one transition may take (configure waits for the Teensy's HELLO).
TRANSITION_TIMEOUT_S = 30.0
_SPIN_S = 0.05


def drive_transitions(
    nodes: Sequence[NodeLaunch],
    namespace: str,
    *,
    alive: Callable[[], bool] = lambda: True,
    log: Callable[[str], None] = print,
    service_timeout_s: float = SERVICE_TIMEOUT_S,
    transition_timeout_s: float = TRANSITION_TIMEOUT_S,
) -> bool:
    """Drive every node's :attr:`NodeLaunch.transitions` through its service.

    :param nodes: the managed nodes (those with transitions; others are skipped).
    :param namespace: the graph's namespace (``''``: none).
    :param alive: false once a process of the graph has died (stop waiting).
    :param log: where the lines go.
    :return: whether every transition succeeded.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    managed = [n for n in nodes if n.transitions]
    if not managed:
        return True
    context = rclpy.Context()
    # Our own context, no signal handlers: the caller (the launcher) handles signals.
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('quadfloat_lifecycle_manager', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        return all(
            _drive_one(executor, node, n, namespace, alive, log, service_timeout_s,
                       transition_timeout_s)
            for n in managed
        )  # fmt: skip
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def _drive_one(
    executor,
    node,
    target: NodeLaunch,
    namespace: str,
    alive: Callable[[], bool],
    log: Callable[[str], None],
    service_timeout_s: float,
    transition_timeout_s: float,
) -> bool:
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState

    service = f'{namespace}/{target.name}/change_state'
    client = node.create_client(ChangeState, service)

    def spin_until(condition: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline or not alive():
                return False
            executor.spin_once(timeout_sec=_SPIN_S)
        return True

    if not spin_until(client.service_is_ready, service_timeout_s):
        why = 'its process ended' if not alive() else f'not within {service_timeout_s:.0f} s'
        log(f'quadfloat sim: {target.name}: no lifecycle service {service} ({why})')
        return False
    for label in target.transitions:
        request = ChangeState.Request(
            transition=Transition(id=getattr(Transition, f'TRANSITION_{label.upper()}'))
        )
        future = client.call_async(request)
        if not spin_until(future.done, transition_timeout_s) or not future.result().success:
            log(
                f'quadfloat sim: {target.name}: {label} failed (its log says why): '
                'stopping the graph'
            )
            return False
        log(f'quadfloat sim: {target.name}: {label} -> {TRANSITION_GOALS.get(label, "?")}')
    return True
