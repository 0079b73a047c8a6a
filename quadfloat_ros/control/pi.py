# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One PI loop with conditional anti-windup: gains, state, step, reset, retune.

The anti-windup rule and the bumpless re-tuning are explained in
:mod:`quadfloat_ros.control.controllers` and ``docs/control.md``; the pose controller
and the controller node's step (there) are built on these.  This module does not import
rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

from quadfloat_ros.control.errors import ControlError

#: An achieved output counts as "limited" when it differs from the request by more than
#: this fraction of the loop's limit: far above float rounding in the mixer, far below
#: any saturation that matters.
ACHIEVED_TOLERANCE_FRACTION = 1e-6


def finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise :class:`ControlError` naming ``name``."""
    if isinstance(value, (str, bytes)):  # float('1') would quietly accept text
        raise ControlError(f'{name} = {value!r}: must be a number')
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ControlError(f'{name} = {value!r}: must be a number') from None
    if not math.isfinite(v):
        raise ControlError(f'{name} = {value!r}: must be finite')
    return v


def _clip(value: float, limit: float) -> float:
    return min(max(value, -limit), limit)


# --------------------------------------------------------------------------------------
# One PI loop
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PIGains:
    """Gains of one PI loop: output = kp e + ki integral(e dt), saturated to +-limit.

    :param kp: proportional gain (>= 0), output unit per error unit.
    :param ki: integral gain (>= 0), output unit per (error unit s).
    :param limit: output saturation (> 0), output unit.
    :raises ControlError: on a negative, zero (limit) or non-finite value.
    """

    kp: float
    ki: float
    limit: float

    def __post_init__(self) -> None:
        for name in ('kp', 'ki', 'limit'):
            value = finite_float(f'PIGains.{name}', getattr(self, name))
            # Signs are the controller's business (see PoseController); a negative gain
            # here would silently flip a loop.
            if value < 0.0 or (name == 'limit' and value == 0.0):
                rule = '> 0' if name == 'limit' else '>= 0'
                raise ControlError(f'PIGains.{name} = {value!r}: must be {rule}')


@dataclass(frozen=True)
class PIState:
    """State of one PI loop.

    :param integral: the integral TERM, ``ki * integral(e dt)``, in output units.  Keeping
        the term (not the bare integral of the error) makes a change of ``ki`` bumpless:
        it is the re-scaling ``integral(e) * ki_old / ki_new`` done once and for all, and
        it stays defined when ``ki`` passes through 0.
    :param last_output: the (saturated) output of the previous step, which the achieved
        output of the mixer is compared with.
    """

    integral: float = 0.0
    last_output: float = 0.0


def pi_step(
    gains: PIGains,
    state: PIState,
    error: float,
    dt: float,
    achieved: float | None = None,
    feedforward: float | None = None,
) -> tuple[float, PIState]:
    """Advance one PI loop by one sample.

    ``output = clip(kp * error + integral + feedforward, +-limit)``; then the integral
    integrates ``ki * error * dt`` (forward Euler) unless the loop is limited in that
    direction:

    * limited high: the request ``kp * error + integral + feedforward > limit``, or
      ``achieved`` is below the previous output (the mixer delivered less than asked);
    * limited low: the mirror image.

    The feed-forward is part of the request, so a saturation it causes stops the
    integral too (it cannot wind up behind a feed-forward at the limit).

    :param gains: the loop's gains.
    :param state: state after the previous step (not modified).
    :param error: setpoint minus measurement, finite.
    :param dt: time since the previous step in s, finite and > 0.
    :param achieved: what the mixer actually delivered for the previous output
        (``state.last_output``), or None when not known (then only the loop's own
        saturation drives the anti-windup).
    :param feedforward: added to the request, in output units (None: none; the
        arithmetic is then exactly that of a loop without one).
    :return: ``(output, new_state)``.
    :raises ControlError: on a non-finite error/achieved/feedforward or a non-positive dt.
    """
    e = finite_float('error', error)
    step = finite_float('dt', dt)
    if step <= 0.0:
        raise ControlError(f'dt = {dt!r}: must be > 0 s')
    request = gains.kp * e + state.integral
    if feedforward is not None:
        request += finite_float('feedforward', feedforward)
    output = _clip(request, gains.limit)
    limited_high = request > gains.limit
    limited_low = request < -gains.limit
    if achieved is not None:
        got = finite_float('achieved', achieved)
        tolerance = ACHIEVED_TOLERANCE_FRACTION * gains.limit
        limited_high = limited_high or got < state.last_output - tolerance
        limited_low = limited_low or got > state.last_output + tolerance
    increment = gains.ki * e * step
    if (increment > 0.0 and limited_high) or (increment < 0.0 and limited_low):
        increment = 0.0  # the integral may only shrink while the output is limited
    integral = _clip(state.integral + increment, gains.limit)
    return output, PIState(integral=integral, last_output=output)


def pi_reset(gains: PIGains, output_to_hold: float | None = None) -> PIState:
    """Return a fresh state.

    :param gains: the loop's gains (for the limit).
    :param output_to_hold: None: integral 0 (the output then starts at ``kp * e``).
        A value: the integral is set to it (clipped to the limit), so that at zero error
        the output continues at that value; pass the last output for a bumpless reset.
    :return: the new state.
    :raises ControlError: on a non-finite ``output_to_hold``.
    """
    if output_to_hold is None:
        return PIState()
    held = _clip(finite_float('output_to_hold', output_to_hold), gains.limit)
    return PIState(integral=held, last_output=held)


def pi_retune(old: PIGains, new: PIGains, state: PIState, error: float) -> PIState:
    """Carry a state over a gain change so that the output does not jump.

    At the last error ``e`` the output was ``kp_old e + I``; the new integral is chosen so
    that ``kp_new e + I_new`` is the same value.  A change of ``ki`` alone needs nothing
    (the state holds the integral term).  Two cases cannot be bumpless and say so: with
    ``new.ki == 0`` the integral is dropped (a P loop must not keep a frozen offset), and
    an output beyond a reduced ``new.limit`` is clipped to it.

    :param old: gains in use until now.
    :param new: gains to use from now on.
    :param state: state produced with ``old``.
    :param error: the error of the last step.
    :return: the state to use with ``new``.
    :raises ControlError: on a non-finite error.
    """
    e = finite_float('error', error)
    if new.ki == 0.0:
        return PIState(integral=0.0, last_output=_clip(state.last_output, new.limit))
    integral = _clip(old.kp * e + state.integral - new.kp * e, new.limit)
    return PIState(integral=integral, last_output=_clip(state.last_output, new.limit))


@dataclass(frozen=True)
class PI:
    """A PI loop's gains with its step functions as methods (state stays outside).

    :param gains: the loop's gains.
    """

    gains: PIGains

    def step(
        self, state: PIState, error: float, dt: float, achieved: float | None = None
    ) -> tuple[float, PIState]:
        """Run :func:`pi_step` with these gains.

        :return: ``(output, new_state)``.
        """
        return pi_step(self.gains, state, error, dt, achieved)

    def reset(self, output_to_hold: float | None = None) -> PIState:
        """Run :func:`pi_reset` with these gains.

        :return: the fresh state.
        """
        return pi_reset(self.gains, output_to_hold)

    def retune(self, new: PIGains, state: PIState, error: float) -> tuple[PI, PIState]:
        """Switch to new gains bumplessly (:func:`pi_retune`).

        :return: ``(PI with the new gains, carried state)``.
        """
        return PI(new), pi_retune(self.gains, new, state, error)
