# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Bring the graph's managed (lifecycle) nodes up: ``quadfloat sim``'s lifecycle manager.

Each managed node's startup transitions go through its ``change_state`` service;
one that fails stops the bring-up.  Not the nodes' own transitions
(:mod:`quadfloat_ros.nodes.teensy_bridge`).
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
#: Wall seconds an answer to a request may take before the node's state is asked.
ANSWER_S = 2.0
#: Times a transition request that the node did not take up is sent again.
RESENDS = 5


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

    For each node with startup transitions (:data:`~quadfloat_ros.graph.description.
    LIFECYCLE_STARTUP`: the Teensy bridge's configure, then activate), call its
    ``lifecycle_msgs/srv/ChangeState`` service (``<namespace>/<node>/change_state``, which
    rclpy's LifecycleNode offers) with each transition in turn, once the service is there.
    A transition that fails (the node logged why: a missing device, another protocol
    version) or a node that dies or never offers the service stops the bring-up, and
    ``quadfloat sim`` stops the graph.  What nav2's lifecycle_manager does with
    ``autostart``; ours because the pip stack has neither nav2 nor ``ros2 lifecycle``.  The
    launch file does the same with launch_ros' ChangeState events.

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
    from lifecycle_msgs.srv import ChangeState, GetState

    base = f'{namespace}/{target.name}'
    change = node.create_client(ChangeState, f'{base}/change_state')
    get = node.create_client(GetState, f'{base}/get_state')

    def spin_until(condition: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline or not alive():
                return False
            executor.spin_once(timeout_sec=_SPIN_S)
        return True

    def state() -> str | None:
        """The node's state now, or None: no answer (busy in a transition, or lost)."""
        future = get.call_async(GetState.Request())
        if spin_until(future.done, ANSWER_S):
            return str(future.result().current_state.label)
        return None

    def answered() -> bool:
        return state() is not None

    # Ready means answering: a service can be listed by a process that is gone (a
    # SIGKILLed one stays in the graph for ~20 s) or matched on one side only, and a
    # request sent then is lost.  A get_state that comes back proves both ways work.
    ready = lambda: change.service_is_ready() and get.service_is_ready()  # noqa: E731
    if not (spin_until(ready, service_timeout_s) and spin_until(answered, service_timeout_s)):
        why = 'its process ended' if not alive() else f'not within {service_timeout_s:.0f} s'
        log(f'quadfloat sim: {target.name}: no lifecycle service {base}/change_state ({why})')
        return False
    for label in target.transitions:
        goal = TRANSITION_GOALS.get(label, '?')
        request = ChangeState.Request(
            transition=Transition(id=getattr(Transition, f'TRANSITION_{label.upper()}'))
        )
        ok = _transition(change, request, goal, state, spin_until, alive, transition_timeout_s)
        if not ok:
            why = 'its log says why' if ok is False else 'no answer'
            log(f'quadfloat sim: {target.name}: {label} failed ({why}): stopping the graph')
            return False
        log(f'quadfloat sim: {target.name}: {label} -> {goal}')
    return True


def _transition(change, request, goal, state, spin_until, alive, timeout_s) -> bool | None:
    """Send one transition until it is answered; True when it reached ``goal``, False
    when refused, None without an answer.

    An answer that does not come (the request or the answer lost; the node busy in the
    transition: configure waits for the Teensy) is followed by a look at the node's
    state, and the request is sent again (at most :data:`RESENDS` times); a duplicate
    that arrives after the first succeeded is refused, so a refusal counts as success
    when the node is in the goal state.
    """
    futures = [change.call_async(request)]
    deadline = time.monotonic() + timeout_s
    last = time.monotonic()
    while time.monotonic() < deadline and alive():
        spin_until(lambda: any(f.done() for f in futures), _SPIN_S)
        done = [f for f in futures if f.done()]
        if any(f.result().success for f in done):
            return True
        if done:
            return state() == goal
        if time.monotonic() - last >= ANSWER_S:
            if state() == goal:
                return True
            if len(futures) <= RESENDS:
                futures.append(change.call_async(request))
            last = time.monotonic()
    return None
