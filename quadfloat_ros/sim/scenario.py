# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Reference signals of the paper's experiments, as pure functions of time.

A :class:`Scenario` is a frozen, right-continuous table of breakpoints: a pose setpoint
(eqs. y_step, psi_step, hold; waypoints in :mod:`~quadfloat_ros.sim.waypoints`) or an
open-loop wrench (the validation pulses, the identification PRBS).  :data:`SCENARIOS`
maps the command line's names to their factories (docs/control.md, Scenarios).
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
import math
from types import MappingProxyType
from typing import Any

from quadfloat_ros.params import ScenarioParams
from quadfloat_ros.sim.errors import ScenarioError

__all__ = [
    'ScenarioError',
    'Scenario',
    'y_step',
    'psi_staircase',
    'impulse',
    'hold',
    'prbs',
    'prbs7_bits',
    'PRBS_BIT_S',
    'PRBS_BITS',
    'SCENARIOS',
    'build_scenario',
    'PAPER_IMPULSE_TORQUE_N_M',
    'IMPULSE_AXES',
]

#: Torque pulses of the paper's model validation (text says "N/m"; torques are N m).
PAPER_IMPULSE_TORQUE_N_M: Mapping[str, float] = MappingProxyType(
    {'roll': 0.1, 'pitch': 0.1, 'yaw': 0.005}
)
#: Axis name -> index in (T_tot, tau_phi, tau_theta, tau_psi).
IMPULSE_AXES: Mapping[str, int] = MappingProxyType({'roll': 1, 'pitch': 2, 'yaw': 3})

#: Half-bit time of the identification PRBS per axis (``quadfloat identify``,
#: docs/identification.md): about a third of the period of the roll / pitch
#: oscillation (sqrt(K / I) = 28.6 rad/s, 0.22 s) so each switch rings it, and the
#: yaw time constant I_zz / D_N = 0.39 s.
PRBS_BIT_S: Mapping[str, float] = MappingProxyType({'roll': 0.08, 'pitch': 0.08, 'yaw': 0.4})

#: Bits of the registered PRBS scenarios (half a PRBS7 period: 13 s roll / pitch, 53 s yaw).
PRBS_BITS = 63


def finite_number(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise :class:`ScenarioError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f'{name} = {value!r}: must be a number')
    v = float(value)
    if not math.isfinite(v):
        raise ScenarioError(f'{name} = {value!r}: must be finite')
    return v


def positive_number(name: str, value: Any) -> float:
    """Return ``value`` as a float > 0, or raise :class:`ScenarioError` naming ``name``."""
    v = finite_number(name, value)
    if v <= 0.0:
        raise ScenarioError(f'{name} = {value!r}: must be > 0')
    return v


@dataclass(frozen=True)
class Scenario:
    """A reference signal: breakpoints ``(t_s, *values)`` held (or interpolated) in time.

    :param name: registry or file name.
    :param duration_s: how long a run of this scenario lasts.
    :param kind: ``'setpoint'`` (values are x_m, y_m, psi_rad) or ``'wrench'`` (values
        are thrust_n, tau_phi_n_m, tau_theta_n_m, tau_psi_n_m, open loop).
    :param breakpoints: strictly increasing times, the first at 0 s.
    :param interpolation: ``'hold'`` (piecewise constant) or ``'linear'``.
    :param description: one line for logs and plots.
    :raises ScenarioError: on an invalid table (naming the entry).
    """

    name: str
    duration_s: float
    kind: str
    breakpoints: tuple[tuple[float, ...], ...]
    interpolation: str = 'hold'
    description: str = ''

    def __post_init__(self) -> None:
        where = f'scenario {self.name!r}'
        if self.kind not in ('setpoint', 'wrench'):
            raise ScenarioError(f'{where}: kind = {self.kind!r}: must be setpoint or wrench')
        if self.interpolation not in ('hold', 'linear'):
            raise ScenarioError(
                f'{where}: interpolation = {self.interpolation!r}: must be hold or linear'
            )
        positive_number(f'{where}: duration_s', self.duration_s)
        if not self.breakpoints:
            raise ScenarioError(f'{where}: breakpoints: at least one is needed')
        width = 1 + (3 if self.kind == 'setpoint' else 4)
        previous = -math.inf
        for i, row in enumerate(self.breakpoints):
            if len(row) != width:
                raise ScenarioError(
                    f'{where}: breakpoints[{i}] = {row!r}: must have {width} values (t_s, ...)'
                )
            for j, v in enumerate(row):
                finite_number(f'{where}: breakpoints[{i}][{j}]', v)
            if row[0] <= previous:
                raise ScenarioError(
                    f'{where}: breakpoints[{i}].t_s = {row[0]!r}: times '
                    f'must increase (previous {previous})'
                )
            previous = row[0]
        if self.breakpoints[0][0] != 0.0:
            raise ScenarioError(
                f'{where}: breakpoints[0].t_s = {self.breakpoints[0][0]!r}: '
                'the first breakpoint must be at 0 s'
            )

    @property
    def is_open_loop(self) -> bool:
        """True when the scenario commands a wrench rather than a setpoint."""
        return self.kind == 'wrench'

    @property
    def change_times_s(self) -> tuple[float, ...]:
        """Times after 0 s at which the value changes (ramps start with 'linear')."""
        out = []
        for prev, row in zip(self.breakpoints, self.breakpoints[1:]):
            if row[1:] != prev[1:]:
                out.append(row[0])
        return tuple(out)

    def _value_at(self, t: float) -> tuple[float, ...]:
        time = finite_number('t', t)
        times = [row[0] for row in self.breakpoints]
        # Right-continuous: at a breakpoint the new value holds; before 0 s the first.
        i = max(bisect.bisect_right(times, time) - 1, 0)
        row = self.breakpoints[i]
        if self.interpolation == 'hold' or i + 1 >= len(self.breakpoints) or time < 0.0:
            return tuple(row[1:])
        nxt = self.breakpoints[i + 1]
        frac = (time - row[0]) / (nxt[0] - row[0])
        return tuple(a + frac * (b - a) for a, b in zip(row[1:], nxt[1:]))

    def setpoint_at(self, t: float) -> tuple[float, float, float]:
        """Pose setpoint at time ``t``.

        :param t: seconds since the start of the run.
        :return: (x_d m, y_d m, psi_d rad); psi is not wrapped (the controller wraps the
            error), so a staircase may climb past pi.
        :raises ScenarioError: for an open-loop scenario or a non-finite t.
        """
        if self.kind != 'setpoint':
            raise ScenarioError(f'scenario {self.name!r} is open loop: use wrench_at()')
        x, y, psi = self._value_at(t)
        return (x, y, psi)

    def wrench_at(self, t: float) -> tuple[float, float, float, float]:
        """Open-loop wrench at time ``t``.

        :param t: seconds since the start of the run.
        :return: (T_tot N, tau_phi N m, tau_theta N m, tau_psi N m).
        :raises ScenarioError: for a closed-loop scenario or a non-finite t.
        """
        if self.kind != 'wrench':
            raise ScenarioError(f'scenario {self.name!r} is closed loop: use setpoint_at()')
        thrust, tau_phi, tau_theta, tau_psi = self._value_at(t)
        return (thrust, tau_phi, tau_theta, tau_psi)


# --------------------------------------------------------------------------------------
# Factories
# --------------------------------------------------------------------------------------


def y_step(step_time_s: float = 5.0, size_m: float = 0.1, duration_s: float = 200.0) -> Scenario:
    """Eq. y_step: y_d = 0 before ``step_time_s``, ``size_m`` after; x_d = psi_d = 0.

    :param step_time_s: t_step (> 0; 0 would make the step the initial setpoint).
    :param size_m: the step (paper: 0.1 m).
    :param duration_s: run length (> step_time_s).
    :raises ScenarioError: on a bad time or size.
    """
    t_step = positive_number('y_step.step_time_s', step_time_s)
    size = finite_number('y_step.size_m', size_m)
    duration = positive_number('y_step.duration_s', duration_s)
    if duration <= t_step:
        raise ScenarioError(
            f'y_step.duration_s = {duration_s!r}: must exceed step_time_s = {step_time_s!r}'
        )
    return Scenario(
        name='y-step',
        duration_s=duration,
        kind='setpoint',
        breakpoints=((0.0, 0.0, 0.0, 0.0), (t_step, 0.0, size, 0.0)),
        description=f'eq. y_step: y_d 0 -> {size} m at {t_step} s',
    )


def psi_staircase(
    stair_rad: float = 0.1745,
    period_s: float = 5.0,
    n_stairs: int = 4,
    duration_s: float | None = None,
) -> Scenario:
    """Eq. psi_step: psi_d = k * stair_rad on [k period, (k + 1) period), k = 0..n_stairs.

    :param stair_rad: stair height (paper: 0.1745 rad = 10 degrees).
    :param period_s: time on each stair (paper: 5 s).
    :param n_stairs: number of stairs climbed after the first, at 0 rad.
    :param duration_s: run length; default ``(n_stairs + 1) * period_s``.
    :raises ScenarioError: on a bad value.
    """
    stair = finite_number('psi_staircase.stair_rad', stair_rad)
    period = positive_number('psi_staircase.period_s', period_s)
    if isinstance(n_stairs, bool) or not isinstance(n_stairs, int) or n_stairs < 1:
        raise ScenarioError(f'psi_staircase.n_stairs = {n_stairs!r}: must be an integer >= 1')
    duration = (
        (n_stairs + 1) * period
        if duration_s is None
        else positive_number('psi_staircase.duration_s', duration_s)
    )
    rows = tuple((k * period, 0.0, 0.0, k * stair) for k in range(n_stairs + 1))
    return Scenario(
        name='psi-staircase',
        duration_s=duration,
        kind='setpoint',
        breakpoints=rows,
        description=f'eq. psi_step: {n_stairs} stairs of {stair} rad every {period} s',
    )


def impulse(
    axis: str,
    torque_n_m: float,
    start_s: float = 1.0,
    duration_s: float = 1.5,
    thrust_n: float = 2.0,
    run_duration_s: float = 10.0,
) -> Scenario:
    """Open-loop torque pulse of the model validation.

    :param axis: 'roll', 'pitch' or 'yaw'.
    :param torque_n_m: pulse height (paper: 0.1, 0.1, 0.005 N m).
    :param start_s: pulse start (>= 0).
    :param duration_s: pulse length (paper: 1.5 s).
    :param thrust_n: T_tot held all along, so the rotors can make a torque of either sign.
    :param run_duration_s: run length (>= end of the pulse).
    :raises ScenarioError: on an unknown axis or bad value.
    """
    if axis not in IMPULSE_AXES:
        raise ScenarioError(f'impulse.axis = {axis!r}: must be one of {", ".join(IMPULSE_AXES)}')
    torque = finite_number('impulse.torque_n_m', torque_n_m)
    start = finite_number('impulse.start_s', start_s)
    if start < 0.0:
        raise ScenarioError(f'impulse.start_s = {start_s!r}: must be >= 0')
    length = positive_number('impulse.duration_s', duration_s)
    thrust = finite_number('impulse.thrust_n', thrust_n)
    if thrust < 0.0:
        raise ScenarioError(f'impulse.thrust_n = {thrust_n!r}: must be >= 0 (rotors only push)')
    run = positive_number('impulse.run_duration_s', run_duration_s)
    if run < start + length:
        raise ScenarioError(
            f'impulse.run_duration_s = {run_duration_s!r}: ends before the '
            f'pulse does ({start + length} s)'
        )
    on = [thrust, 0.0, 0.0, 0.0]
    on[IMPULSE_AXES[axis]] = torque
    rest = (thrust, 0.0, 0.0, 0.0)
    rows: list[tuple[float, ...]] = [(0.0,) + rest] if start > 0.0 else []
    rows += [(start,) + tuple(on), (start + length,) + rest]
    return Scenario(
        name=f'{axis}-impulse',
        duration_s=run,
        kind='wrench',
        breakpoints=tuple(rows),
        description=f'{axis} torque {torque} N m for {length} s at {start} s',
    )


def prbs7_bits() -> tuple[int, ...]:
    """Return one period (127 bits) of the maximum-length sequence x^7 + x^6 + 1.

    A 7-bit Fibonacci LFSR from the all-ones state: 64 ones and 63 zeros, so a +-A
    signal of it has a mean of A / 127 and a flat spectrum up to about 1 / (3 bit).
    """
    state = 0x7F
    out = []
    for _ in range(127):
        bit = ((state >> 6) ^ (state >> 5)) & 1
        out.append(state & 1)
        state = ((state << 1) | bit) & 0x7F
    return tuple(out)


def prbs(
    axis: str,
    amplitude_n_m: float,
    bit_s: float,
    *,
    start_s: float = 1.0,
    n_bits: int = PRBS_BITS,
    thrust_n: float = 2.0,
    tail_s: float = 2.0,
) -> Scenario:
    """Open-loop pseudo-random binary torque on one axis (identification excitation).

    Each bit of the PRBS7 sequence is sent Manchester-coded, as ``bit_s`` of
    ``+amplitude`` then ``bit_s`` of ``-amplitude`` (a 1) or the reverse (a 0), from
    ``start_s``, over a held ``thrust_n``; then ``tail_s`` of rest.  The doublets keep
    the mean torque zero over every bit, so the tilt cannot walk the vehicle across the
    pool (a plain PRBS's runs of equal bits drift it 0.5 m in 12 s: the sway damping is
    weak).  With 0.1 N m on roll or pitch the static tilt is 0.1 / (rho g nabla GM) =
    0.047 rad and a reversal rings to about 0.065 rad on the default vehicle: within the
    supervisor's 0.1 rad arming limit and its 0.3 rad cut-off.

    :param axis: 'roll', 'pitch' or 'yaw'.
    :param amplitude_n_m: torque magnitude.
    :param bit_s: half-bit time (> 0): each bit lasts ``2 bit_s``.
    :param start_s: first bit (>= 0).
    :param n_bits: bits (1 .. 127) of the sequence.
    :param thrust_n: T_tot held all along (>= 0).
    :param tail_s: rest after the last bit (>= 0).
    :raises ScenarioError: on a bad value.
    """
    if axis not in IMPULSE_AXES:
        raise ScenarioError(f'prbs.axis = {axis!r}: must be one of {", ".join(IMPULSE_AXES)}')
    amp = finite_number('prbs.amplitude_n_m', amplitude_n_m)
    bit = positive_number('prbs.bit_s', bit_s)
    start = finite_number('prbs.start_s', start_s)
    thrust = finite_number('prbs.thrust_n', thrust_n)
    tail = finite_number('prbs.tail_s', tail_s)
    if start < 0.0 or thrust < 0.0 or tail < 0.0:
        raise ScenarioError(
            f'prbs: start_s = {start_s!r}, thrust_n = {thrust_n!r}, '
            f'tail_s = {tail_s!r}: must be >= 0'
        )
    if isinstance(n_bits, bool) or not isinstance(n_bits, int) or not 1 <= n_bits <= 127:
        raise ScenarioError(f'prbs.n_bits = {n_bits!r}: must be an integer in 1 .. 127')
    rest = (thrust, 0.0, 0.0, 0.0)
    rows: list[tuple[float, ...]] = [(0.0,) + rest] if start > 0.0 else []
    for k, b in enumerate(prbs7_bits()[:n_bits]):
        for half, sign in enumerate((1.0, -1.0) if b else (-1.0, 1.0)):
            on = [thrust, 0.0, 0.0, 0.0]
            on[IMPULSE_AXES[axis]] = sign * amp
            rows.append((start + (2 * k + half) * bit,) + tuple(on))
    end = start + 2 * n_bits * bit
    rows.append((end,) + rest)
    return Scenario(
        name=f'{axis}-prbs',
        duration_s=end + tail,
        kind='wrench',
        breakpoints=tuple(rows),
        description=f'{axis} PRBS7 +-{amp} N m, {n_bits} doublets of 2 x {bit} s at {start} s',
    )


def hold(
    duration_s: float = 30.0, x_m: float = 0.0, y_m: float = 0.0, psi_rad: float = 0.0
) -> Scenario:
    """Hold one pose.

    :raises ScenarioError: on a bad value.
    """
    row = (
        0.0,
        finite_number('hold.x_m', x_m),
        finite_number('hold.y_m', y_m),
        finite_number('hold.psi_rad', psi_rad),
    )
    return Scenario(
        name='hold',
        duration_s=positive_number('hold.duration_s', duration_s),
        kind='setpoint',
        breakpoints=(row,),
        description=f'hold ({row[1]}, {row[2]}, {row[3]})',
    )


def _impulse_torque(p: ScenarioParams, axis: str) -> float:
    return {
        'roll': p.impulse_roll_torque_n_m,
        'pitch': p.impulse_pitch_torque_n_m,
        'yaw': p.impulse_yaw_torque_n_m,
    }[axis]


def _impulse_factory(axis: str) -> Callable[[ScenarioParams], Scenario]:
    def build(p: ScenarioParams) -> Scenario:
        return impulse(
            axis,
            _impulse_torque(p, axis),
            start_s=p.impulse_start_s,
            duration_s=p.impulse_duration_s,
            thrust_n=p.impulse_thrust_n,
            run_duration_s=p.impulse_run_duration_s,
        )

    return build


def _prbs_factory(axis: str) -> Callable[[ScenarioParams], Scenario]:
    # The impulse's torque and thrust: the same safe size, as a +- sequence.
    def build(p: ScenarioParams) -> Scenario:
        return prbs(
            axis,
            _impulse_torque(p, axis),
            PRBS_BIT_S[axis],
            start_s=p.impulse_start_s,
            thrust_n=p.impulse_thrust_n,
        )

    return build


#: Scenario name -> factory taking the ``scenario`` config section.
SCENARIOS: Mapping[str, Callable[[ScenarioParams], Scenario]] = MappingProxyType(
    {
        'y-step': lambda p: y_step(p.y_step_time_s, p.y_step_size_m, p.y_step_duration_s),
        'psi-staircase': lambda p: psi_staircase(
            p.psi_stair_rad, p.psi_stair_period_s, p.psi_n_stairs
        ),
        'roll-impulse': _impulse_factory('roll'),
        'pitch-impulse': _impulse_factory('pitch'),
        'yaw-impulse': _impulse_factory('yaw'),
        'hold': lambda p: hold(p.hold_duration_s),
        'roll-prbs': _prbs_factory('roll'),
        'pitch-prbs': _prbs_factory('pitch'),
        'yaw-prbs': _prbs_factory('yaw'),
    }
)


def build_scenario(name: str, params: ScenarioParams | None = None) -> Scenario:
    """Build a registered scenario.

    :param name: a key of :data:`SCENARIOS`.
    :param params: the ``scenario`` config section (default: its defaults).
    :raises ScenarioError: on an unknown name.
    """
    if name not in SCENARIOS:
        raise ScenarioError(f'scenario {name!r}: unknown (known: {", ".join(SCENARIOS)})')
    return SCENARIOS[name](params if params is not None else ScenarioParams())
