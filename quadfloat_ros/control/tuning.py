# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""PI design for the sailing loops: analytic linear plants and loop shaping.

The paper's MATLAB PID Tuner method done in the open (docs/control.md, Tuning), from
:mod:`~quadfloat_ros.control.plants`, :mod:`~quadfloat_ros.control.loop_shaping` and
:mod:`~quadfloat_ros.control.loop_analysis`, all importable from here;
:func:`design_controller` designs a vehicle's three loops.  numpy and scipy only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from quadfloat_ros.control.loop_analysis import (
    SETTLING_BAND,
    DesignStep,
    closed_loop_step,
    loop_margins,
    step_metrics,
)
from quadfloat_ros.control.loop_shaping import (
    FALLBACK_INTEGRAL_RATIO,
    PIDTUNE_DEFAULT_PHASE_MARGIN_DEG,
    RESPONSE_TIME_CROSSOVER_PRODUCT,
    PIDesign,
    crossover_from_response_time,
    design_pi,
    design_pi_for_response_time,
    design_pi_for_rise_time,
    max_crossover_rad_s,
    pi_at_crossover,
)
from quadfloat_ros.control.plants import (
    LOOP_AXES,
    PAPER_MOTOR_DELAY_S,
    ActuatorModel,
    DesignError,
    LinearPlant,
    actuator_plant,
    loop_plant,
    pade_coefficients,
    pitch_plant,
    roll_plant,
    vehicle_actuator,
    with_actuator,
    x_from_pitch_plant,
    x_plant,
    y_from_roll_plant,
    y_plant,
    yaw_plant,
)
from quadfloat_ros.params import ControllerParams, VehicleParams, build_section

__all__ = [
    'DesignError',
    'LinearPlant',
    'vehicle_actuator',
    'DesignStep',
    'PIDesign',
    'DesignTargets',
    'ControllerDesign',
    'yaw_plant',
    'roll_plant',
    'pitch_plant',
    'y_from_roll_plant',
    'x_from_pitch_plant',
    'y_plant',
    'x_plant',
    'loop_plant',
    'LOOP_AXES',
    'crossover_from_response_time',
    'max_crossover_rad_s',
    'pi_at_crossover',
    'loop_margins',
    'closed_loop_step',
    'step_metrics',
    'design_pi',
    'design_pi_for_response_time',
    'design_pi_for_rise_time',
    'design_controller',
    'PIDTUNE_DEFAULT_PHASE_MARGIN_DEG',
    'RESPONSE_TIME_CROSSOVER_PRODUCT',
    'FALLBACK_INTEGRAL_RATIO',
    'SETTLING_BAND',
    'ActuatorModel',
    'PAPER_MOTOR_DELAY_S',
    'pade_coefficients',
    'actuator_plant',
    'with_actuator',
]


# --------------------------------------------------------------------------------------
# The three loops of the default vehicle
# --------------------------------------------------------------------------------------

_DEFINITIONS = ('response_time', '0-100', '10-90')


@dataclass(frozen=True)
class DesignTargets:
    """Targets of the paper's tuning (section Controller Tuning).

    :param response_time_xy_s: x/y loops: the paper's "rise-time" of 5 s (after 2.5 s
        proved too aggressive on the hardware), read as the PID Tuner's response time.
    :param response_time_yaw_s: yaw loop: 1 s.
    :param phase_margin_xy_deg: pidtune's default 60 deg.
    :param phase_margin_yaw_deg: pidtune's default 60 deg.
    :param on_infeasible: 'lower_margin' like pidtune (keeps the response time).
    :param definition: meaning of the two times (see the attribute).
    :raises DesignError: on an unknown definition.
    """

    response_time_xy_s: float = 5.0
    response_time_yaw_s: float = 1.0
    phase_margin_xy_deg: float = PIDTUNE_DEFAULT_PHASE_MARGIN_DEG
    phase_margin_yaw_deg: float = PIDTUNE_DEFAULT_PHASE_MARGIN_DEG
    on_infeasible: str = 'lower_margin'
    #: How the two times are read: 'response_time' (the PID Tuner's, wc = 2 / t) or
    #: '0-100' / '10-90' (closed-loop step rise time of the design model, found by
    #: :func:`design_pi_for_rise_time`; '0-100' is Table 1's definition).
    definition: str = 'response_time'

    def __post_init__(self) -> None:
        if self.definition not in _DEFINITIONS:
            raise DesignError(
                f'DesignTargets.definition = {self.definition!r}: must be one '
                f'of {", ".join(_DEFINITIONS)}'
            )


@dataclass(frozen=True)
class ControllerDesign:
    """Designed controller section and the design of each loop."""

    params: ControllerParams
    x: PIDesign
    y: PIDesign
    yaw: PIDesign


def design_controller(
    vehicle: VehicleParams,
    controller: ControllerParams,
    targets: DesignTargets = DesignTargets(),
    *,
    actuator: ActuatorModel | None = None,
) -> ControllerDesign:
    """Design the x, y and yaw PI loops and return the controller section with the gains.

    :param vehicle: the vehicle to linearise.
    :param controller: current section (base thrust, limits are kept).
    :param targets: response times and margins.
    :param actuator: the motor model to design with (in series with each loop plant, the
        delay as Pade); None: ideal motors, the paper's design model.  Pass
        :func:`vehicle_actuator` to design for the vehicle's own motors.
    :return: the new section (validated) and the three designs.
    :raises DesignError: when a target cannot be met under ``targets.on_infeasible``.
    """
    designs = {}
    for axis in LOOP_AXES:
        plant = with_actuator(loop_plant(axis, vehicle, controller.base_thrust_n), actuator)
        yaw = axis == 'yaw'
        time_s = targets.response_time_yaw_s if yaw else targets.response_time_xy_s
        margin = targets.phase_margin_yaw_deg if yaw else targets.phase_margin_xy_deg
        if targets.definition == 'response_time':
            designs[axis] = design_pi_for_response_time(
                plant, time_s, margin, on_infeasible=targets.on_infeasible
            )
        else:
            designs[axis] = design_pi_for_rise_time(
                plant,
                time_s,
                margin,
                definition=targets.definition,
                on_infeasible=targets.on_infeasible,
            )
    raw = dataclasses.asdict(controller)
    raw.update(
        kp_x=designs['x'].kp,
        ki_x=designs['x'].ki,
        kp_y=designs['y'].kp,
        ki_y=designs['y'].ki,
        kp_yaw=designs['yaw'].kp,
        ki_yaw=designs['yaw'].ki,
    )
    return ControllerDesign(
        params=build_section(ControllerParams, raw, 'controller'),
        x=designs['x'],
        y=designs['y'],
        yaw=designs['yaw'],
    )
