# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What may reach a motor: validation of thrust commands and wrenches.

The plant (and a Teensy bridge in its place) calls :func:`check_thrust_command` on every
``motors/thrust_cmd``; the mixer calls :func:`check_wrench` on every ``cmd_wrench``.  A
rejected command raises :class:`CommandRejected` with the reason; the caller logs it and
sets the motors to zero thrust.  Nothing non-finite, negative or above the limit passes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

from quadfloat_ros.model.mixer import MOTOR_NAMES
from quadfloat_ros.safety.errors import CommandRejected

ZERO_THRUST: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CheckedThrust:
    """A thrust command that passed the checks.

    ``clamped`` is True when a value was outside [0, max] and was clamped to it.
    """

    thrusts_n: tuple[float, float, float, float]
    clamped: bool


def check_thrust_command(
    names: Sequence[str],
    efforts: Sequence[float],
    thrust_max_n: float,
    age_s: float,
    max_age_s: float,
) -> CheckedThrust:
    """Validate one ``motors/thrust_cmd`` (JointState ``name`` and ``effort``).

    Names may come in any order but must be exactly motor_1 .. motor_4, once each.

    :param age_s: sim time now minus the command's stamp.
    :param max_age_s: commands older than this are stale.
    :raises CommandRejected: stale, wrong length, unknown/duplicate names, non-finite.
    """
    if not math.isfinite(age_s) or age_s > max_age_s:
        raise CommandRejected(f'stale command: {age_s:.3f} s old (limit {max_age_s} s)')
    if len(efforts) != len(MOTOR_NAMES):
        raise CommandRejected(
            f'effort has {len(efforts)} elements, expected {len(MOTOR_NAMES)} (motor_1..motor_4)'
        )
    if len(names) != len(efforts):
        raise CommandRejected(f'name has {len(names)} elements but effort has {len(efforts)}')
    unknown = [n for n in names if n not in MOTOR_NAMES]
    if unknown:
        raise CommandRejected(
            f'unknown motor name {unknown[0]!r} (expected {", ".join(MOTOR_NAMES)})'
        )
    if len(set(names)) != len(names):
        raise CommandRejected(f'duplicate motor names in {list(names)}')
    by_name = dict(zip(names, efforts))
    out = []
    clamped = False
    for name in MOTOR_NAMES:
        value = float(by_name[name])
        if not math.isfinite(value):
            raise CommandRejected(f'effort of {name} is {value}: not finite')
        limited = min(max(value, 0.0), thrust_max_n)
        clamped = clamped or limited != value
        out.append(limited)
    return CheckedThrust(thrusts_n=(out[0], out[1], out[2], out[3]), clamped=clamped)


def check_wrench(wrench: Sequence[float]) -> tuple[float, float, float, float]:
    """Validate a (T_tot, tau_phi, tau_theta, tau_psi) request.

    :raises CommandRejected: naming the non-finite component.
    """
    labels = (
        'force.z (T_tot)',
        'torque.x (tau_phi)',
        'torque.y (tau_theta)',
        'torque.z (tau_psi)',
    )
    if len(wrench) != 4:
        raise CommandRejected(f'wrench has {len(wrench)} components, expected 4')
    for label, value in zip(labels, wrench):
        if not math.isfinite(float(value)):
            raise CommandRejected(f'{label} is {value}: not finite')
    return (float(wrench[0]), float(wrench[1]), float(wrench[2]), float(wrench[3]))
