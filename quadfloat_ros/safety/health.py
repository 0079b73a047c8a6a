# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One node's health on ``/diagnostics``: rates in and out and fault counters, no ROS.

A :class:`NodeHealth` holds a rate meter per topic and per fault, on sim time (so a
lockstep run reads the nominal rates), and :meth:`NodeHealth.entry` judges them by the
``diagnostics.*`` thresholds (:class:`HealthThresholds`, the same defaults) into one
entry: docs/supervisor.md, Diagnostics of every node.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from quadfloat_ros.safety.diagnostics import (
    DiagnosticEntry,
    DiagnosticsError,
    Metric,
    RateMeter,
    Value,
    event_rate_metric,
    rate_metric,
    status_from_metrics,
)

__all__ = ['HealthThresholds', 'NodeHealth']

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class HealthThresholds:
    """Window and levels of a node's entry (the fields of the ``diagnostics`` section)."""

    window_s: float = 1.0
    rate_warn_fraction: float = 0.9
    rate_error_fraction: float = 0.5
    fault_warn_per_s: float = 1.0
    fault_error_per_s: float = 10.0

    @classmethod
    def of(cls, params: object) -> HealthThresholds:
        """The thresholds of a ``diagnostics`` section (any object with these fields)."""
        return cls(**{k: getattr(params, k) for k in cls.__dataclass_fields__})


class NodeHealth:
    """Rates and fault counters of one node.

    :param name: the entry's name (``/qf1/plant: health``).
    :param hardware_id: e.g. the vehicle's namespace.
    :param thresholds: window and levels.
    :param start_ns: sim time counting began (rates over the first window are taken
        since then).
    """

    def __init__(
        self,
        name: str,
        *,
        hardware_id: str = '',
        thresholds: HealthThresholds | None = None,
        start_ns: int = 0,
    ) -> None:
        self.name = name
        self.hardware_id = hardware_id
        self.thresholds = thresholds or HealthThresholds()
        self._start_ns = start_ns
        self._inputs: dict[str, tuple[RateMeter, float | None]] = {}
        self._outputs: dict[str, tuple[RateMeter, float | None]] = {}
        self._faults: dict[str, RateMeter] = {}
        self.newest_ns = start_ns

    def _meter(self) -> RateMeter:
        return RateMeter(self.thresholds.window_s, self._start_ns)

    def add_input(self, topic: str, expected_hz: float | None = None) -> None:
        """A topic the node reads; ``expected_hz`` judges its rate (None: not judged)."""
        self._inputs[topic] = (self._meter(), expected_hz)

    def add_output(self, topic: str, expected_hz: float | None = None) -> None:
        """A topic the node writes; as :meth:`add_input`."""
        self._outputs[topic] = (self._meter(), expected_hz)

    def add_fault(self, name: str) -> None:
        """A fault the node counts (``deadline_misses``, ``commands_rejected``...)."""
        self._faults[name] = self._meter()

    def _seen(self, table: dict[str, tuple[RateMeter, float | None]], key: str, t: int) -> None:
        entry = table.get(key)
        if entry is None:
            raise DiagnosticsError(
                f'{key!r} is not a topic of {self.name!r} (topics: {", ".join(table)})'
            )
        entry[0].record(t)
        if t > self.newest_ns:
            self.newest_ns = t

    def seen_in(self, topic: str, t_ns: int) -> None:
        """A message of ``topic`` read, stamped (or arrived at) ``t_ns``."""
        self._seen(self._inputs, topic, t_ns)

    def seen_out(self, topic: str, t_ns: int) -> None:
        """A message of ``topic`` written, stamped ``t_ns``."""
        self._seen(self._outputs, topic, t_ns)

    def fault(self, name: str, t_ns: int, count: int = 1) -> None:
        """``count`` faults ``name`` at ``t_ns``."""
        try:
            meter = self._faults[name]
        except KeyError:
            raise DiagnosticsError(
                f'{name!r} is not a fault of {self.name!r} (faults: {", ".join(self._faults)})'
            ) from None
        meter.record(t_ns, count)
        if t_ns > self.newest_ns:
            self.newest_ns = t_ns

    def total(self, name: str) -> int:
        """Faults ``name`` since the start."""
        return self._faults[name].total

    def metrics(self, now_ns: int) -> list[Metric]:
        """Every rate and fault rate at ``now_ns`` (at least the newest event's time)."""
        th = self.thresholds
        now = max(now_ns, self.newest_ns)
        out: list[Metric] = []
        for prefix, table in (('rate_in_hz', self._inputs), ('rate_out_hz', self._outputs)):
            for topic, (meter, expected) in table.items():
                key = f'{prefix}.{topic}'
                if expected is None:
                    out.append(Metric(key, meter.rate_hz(now), None, 'Hz'))
                else:
                    out.append(
                        rate_metric(
                            key,
                            meter,
                            now,
                            expected,
                            warn_fraction=th.rate_warn_fraction,
                            error_fraction=th.rate_error_fraction,
                        )
                    )
        for name, meter in self._faults.items():
            out.append(
                event_rate_metric(
                    f'{name}_per_s',
                    meter,
                    now,
                    warn_per_s=th.fault_warn_per_s,
                    error_per_s=th.fault_error_per_s,
                )
            )
        return out

    def entry(self, now_ns: int, values: Iterable[tuple[str, Value]] = ()) -> DiagnosticEntry:
        """The node's entry at ``now_ns``: the worst metric's level, a message naming
        the metrics that are not OK, the totals and ``values`` after the metrics."""
        now = max(now_ns, self.newest_ns)
        extra: list[tuple[str, Value]] = [
            (f'{name}_total', meter.total) for name, meter in self._faults.items()
        ]
        extra.append(('sim_time_s', now / NS_PER_S))
        extra += list(values)
        return status_from_metrics(
            self.name, self.metrics(now), hardware_id=self.hardware_id, values=extra
        )
