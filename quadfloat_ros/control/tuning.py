# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""PI design for the sailing loops: analytic linear plants and loop shaping.

The paper tuned its PI loops with MATLAB's PID Tuner (response-time target about 5 s for
x/y and 1 s for psi).  This module documents and reproduces that method in the open:

1. Linearise the floating model (eq. Final_model) about rest, straight from
   :class:`~quadfloat_ros.params.schema.VehicleParams` (no simulator involved):

   * yaw:   psi / tau_psi   = 1 / (I_zz s^2 + D_N s)
   * roll:  phi / tau_phi   = 1 / (I_xx s^2 + D_K s + K_phi),  K_phi = rho g nabla GM_T
   * pitch: theta / tau_theta = 1 / (I_yy s^2 + D_M s + K_theta), K_theta = rho g nabla GM_L
   * sway:  y / phi = -T0 / (m s^2 + D_Y s);  surge: x / theta = +T0 / (m s^2 + D_X s)
     (eq. nonlinforce for small angles at psi = 0; T0 = base_thrust_n)

   so the loop plants are x/tau_theta and y/tau_phi (fourth order) and psi/tau_psi.
   Quadratic damping has no slope at rest and drops out.

2. Choose the crossover from the response-time target.  The PID Tuner's "response time"
   is 2 / (0 dB gain crossover frequency), hence ``wc = 2 / t_response``
   (:func:`crossover_from_response_time`).  :func:`design_pi_for_rise_time` instead
   searches the wc whose closed-loop step has a given rise time.

3. Solve for the PI ``C(s) = kp + ki / s`` in closed form so that
   ``C(j wc) G(j wc) = exp(j (-pi + PM))``, i.e. ``|L| = 1`` and phase margin PM at wc:
   with ``G(j wc) = |G| exp(j theta)`` and ``phi_c = -pi + PM - theta``,

       kp = cos(phi_c) / |G|,   ki = -wc sin(phi_c) / |G|.

   A PI only lags, so this needs ``-90 deg < phi_c <= 0``.  When the plant already lags
   more than ``-180 + PM`` at wc, the request is infeasible; pidtune then keeps wc and
   gives up margin, which ``on_infeasible='lower_margin'`` reproduces (the integral
   corner goes to ``FALLBACK_INTEGRAL_RATIO * wc``).  ``'lower_crossover'`` keeps the
   margin and lowers wc instead; ``'raise'`` raises :class:`DesignError`.

4. Report the achieved margins (exact, from polynomial roots), closed-loop poles and the
   metrics of the closed-loop linear step response (:class:`PIDesign`).

Only numpy and scipy are used here; the tests check the results with python-control.
Step 1 lives in :mod:`~quadfloat_ros.control.plants`, steps 2 and 3 in
:mod:`~quadfloat_ros.control.loop_shaping`, step 4 in
:mod:`~quadfloat_ros.control.loop_analysis`; this module designs the three loops of a
vehicle (:func:`design_controller`), and every name of the method is importable from here
too.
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
