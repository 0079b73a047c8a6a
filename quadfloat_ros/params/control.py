# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Configuration sections of the control chain and its experiments.

``controller``, ``mixer``, ``supervisor`` and ``scenario``, declared with
:mod:`~quadfloat_ros.params.spec`; no rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from quadfloat_ros.params.spec import param, require


@dataclass(frozen=True, kw_only=True)
class ControllerParams:
    """x, y, yaw PI loops (eq. control_eta with K_* = PI)."""

    rate_hz: float = param(
        100.0, unit='Hz', min=1.0, max=1000.0, doc='controller rate when not driven by samples'
    )
    base_thrust_n: float = param(
        2.0,
        unit='N',
        min=0.0,
        read_only=False,
        doc='T_tot held while sailing; tilting it gives F_x, F_y',
    )
    kp_x: float = param(
        0.0,
        min=0.0,
        unit='N m/m',
        read_only=False,
        doc='proportional gain, x error -> pitch torque',
    )
    ki_x: float = param(
        0.0,
        min=0.0,
        unit='N m/(m s)',
        read_only=False,
        doc='integral gain, x error -> pitch torque',
    )
    kp_y: float = param(
        0.0,
        min=0.0,
        unit='N m/m',
        read_only=False,
        doc='proportional gain, y error -> roll torque',
    )
    ki_y: float = param(
        0.0,
        min=0.0,
        unit='N m/(m s)',
        read_only=False,
        doc='integral gain, y error -> roll torque',
    )
    kp_yaw: float = param(
        0.0,
        min=0.0,
        unit='N m/rad',
        read_only=False,
        doc='proportional gain, yaw error -> yaw torque',
    )
    ki_yaw: float = param(
        0.0,
        min=0.0,
        unit='N m/(rad s)',
        read_only=False,
        doc='integral gain, yaw error -> yaw torque',
    )
    torque_limit_roll_pitch_n_m: float = param(
        0.3,
        unit='N m',
        min=0.0,
        min_exclusive=True,
        read_only=False,
        doc='output limit of the x and y loops',
    )
    torque_limit_yaw_n_m: float = param(
        0.05,
        unit='N m',
        min=0.0,
        min_exclusive=True,
        read_only=False,
        doc='output limit of the yaw loop',
    )
    sensor_timeout_s: float = param(
        0.2,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='sim time without a pose before the output is zero torque',
    )
    disturbance_feedforward: bool = param(
        False,
        unit='-',
        read_only=False,
        doc="subtract the disturbance_estimator's force and torque from the PI demand "
        '(docs/disturbances.md); switching is bumpless',
    )
    integral_frame: str = param(
        'body',
        unit='-',
        choices=('body', 'odom'),
        doc="the frame the x and y integrals are held in: body (the paper's eq. "
        'control_eta) or odom (turned with the heading, so a turn does not carry the '
        'integral built against a current round with it; docs/control.md)',
    )


@dataclass(frozen=True, kw_only=True)
class DisturbanceEstimatorParams:
    """The external force on x, y and yaw: noise levels of its Kalman filter.

    ``quadfloat_ros.control.disturbance_observer`` runs it (docs/disturbances.md); the
    ``disturbance_estimator`` node starts when ``enabled`` or when
    ``controller.disturbance_feedforward`` is on.
    """

    enabled: bool = param(
        False,
        unit='-',
        doc='start the disturbance_estimator node (also started by '
        'controller.disturbance_feedforward)',
    )
    tilt_source: str = param(
        'model',
        unit='-',
        choices=('model', 'imu'),
        doc='the roll and pitch that tilt the thrust into the planar force: model (the '
        'steady tilt asin(tau / K) of the lagged achieved torques) or imu (the measured '
        'attitude, whose noise becomes force noise; docs/disturbances.md)',
    )
    position_std_m: float = param(
        0.003,
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='standard deviation of the LiDAR position the filter is corrected with',
    )
    acceleration_std_m_s2: float = param(
        0.005,
        unit='m/s^2/sqrt(Hz)',
        min=0.0,
        min_exclusive=True,
        doc='white acceleration noise on x and y: what the model leaves out',
    )
    force_rate_std_n_s: float = param(
        0.02,
        unit='N/s/sqrt(Hz)',
        min=0.0,
        min_exclusive=True,
        doc='how fast the force on x and y may wander (larger: faster, noisier)',
    )
    heading_std_rad: float = param(
        0.003,
        unit='rad',
        min=0.0,
        min_exclusive=True,
        doc='standard deviation of the IMU heading the filter is corrected with',
    )
    angular_acceleration_std_rad_s2: float = param(
        0.05,
        unit='rad/s^2/sqrt(Hz)',
        min=0.0,
        min_exclusive=True,
        doc='white angular acceleration noise on yaw',
    )
    torque_rate_std_n_m_s: float = param(
        0.0002,
        unit='N m/s/sqrt(Hz)',
        min=0.0,
        min_exclusive=True,
        doc='how fast the yaw torque may wander',
    )


@dataclass(frozen=True, kw_only=True)
class MixerParams:
    """Allocation of (T_tot, tau) to the four motors."""

    saturation_policy: str = param(
        'prioritise_attitude',
        unit='-',
        choices=('prioritise_attitude', 'scale_all'),
        doc='what gives way at a motor limit (docs/model.md)',
    )


@dataclass(frozen=True, kw_only=True)
class ScenarioParams:
    """Reference signals of the paper's experiments (eqs. y_step, psi_step, validation).

    ``quadfloat_ros.sim.scenario`` builds the named scenarios from these values.
    """

    y_step_time_s: float = param(5.0, unit='s', min=0.0, doc='t_step of eq. y_step')
    y_step_size_m: float = param(0.1, unit='m', doc='y_d after t_step (paper: 0.1 m)')
    y_step_duration_s: float = param(
        200.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='length of the y-step run (paper settles at 148 s)',
    )
    psi_stair_rad: float = param(0.1745, unit='rad', doc='stair height of eq. psi_step')
    psi_stair_period_s: float = param(
        5.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='time on each stair of eq. psi_step (paper: 5 s)',
    )
    psi_n_stairs: int = param(
        4, unit='-', min=1, max=1000, doc='number of stairs climbed after the first 0 rad stair'
    )
    impulse_start_s: float = param(
        1.0, unit='s', min=0.0, doc='start of the open-loop torque pulse'
    )
    impulse_duration_s: float = param(
        1.5, unit='s', min=0.0, min_exclusive=True, doc='length of the torque pulse (paper: 1.5 s)'
    )
    impulse_roll_torque_n_m: float = param(
        0.1, unit='N m', doc='tau_phi pulse of the roll validation (0.1)'
    )
    impulse_pitch_torque_n_m: float = param(
        0.1, unit='N m', doc='tau_theta pulse of the pitch validation (0.1)'
    )
    impulse_yaw_torque_n_m: float = param(
        0.005, unit='N m', doc='tau_psi pulse of the yaw validation (0.005)'
    )
    impulse_thrust_n: float = param(
        2.0,
        unit='N',
        min=0.0,
        doc='T_tot held during the open-loop runs, so the motors can make a torque of either sign',
    )
    impulse_run_duration_s: float = param(
        10.0, unit='s', min=0.0, min_exclusive=True, doc='length of each open-loop validation run'
    )
    hold_duration_s: float = param(
        30.0, unit='s', min=0.0, min_exclusive=True, doc='length of the hold-position run'
    )


@dataclass(frozen=True, kw_only=True)
class SupervisorParams:
    """Arming, e-stop and failsafes between the mixer and the motors.

    ``quadfloat_ros.safety.supervisor`` applies them; ``docs/supervisor.md`` has the state
    diagram, the failsafe table and the arming checks.  Times are sim time.
    """

    auto_arm: bool = param(
        True,
        unit='-',
        doc='arm once, as soon as the pre-arm checks first pass (the sim '
        'bringup); never again after a disarm, failsafe or e-stop; '
        'false: only the arm service arms (the vehicle)',
    )
    max_tilt_rad: float = param(
        0.3,
        unit='rad',
        min=0.0,
        min_exclusive=True,
        max=0.5 * math.pi,
        doc='tilt acos(cos roll cos pitch) beyond which the motors go '
        'off on that very IMU sample (paper: unstable above '
        '0.3 rad)',
    )
    arm_max_tilt_rad: float = param(
        0.1,
        unit='rad',
        min=0.0,
        min_exclusive=True,
        max=0.5 * math.pi,
        doc='pre-arm: largest tilt at which arming is accepted (at most max_tilt_rad)',
    )
    imu_timeout_s: float = param(
        0.1,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no finite IMU sample for longer than this: motors off; '
        'also the pre-arm freshness of the IMU',
    )
    lidar_timeout_s: float = param(
        0.2,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no valid LiDAR position for longer than this: position '
        'loop off (roll and pitch torque 0, thrust and yaw '
        'kept); also the pre-arm freshness of both LiDARs '
        '(= controller.sensor_timeout_s)',
    )
    lidar_motors_off_timeout_s: float = param(
        2.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no valid LiDAR position for longer than this: motors off (> lidar_timeout_s)',
    )
    bounds_margin_m: float = param(
        0.02,
        unit='m',
        min=0.0,
        doc='how far the hull (vehicle.hull_radius_m) may reach past '
        'the pool or pipe wall in the position estimate before '
        'it counts as outside (contact, LiDAR noise)',
    )
    bounds_timeout_s: float = param(
        0.1,
        unit='s',
        min=0.0,
        doc='outside the bounds for at least this long: motors off '
        '(0: on the first position outside)',
    )
    command_timeout_s: float = param(
        0.1,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='a thrust command older than this when it reaches the supervisor gives zero thrust',
    )
    battery_required: bool = param(
        False,
        unit='-',
        doc='the battery pre-arm check applies before any battery reading came (the '
        'graph sets it with a bridge); false: the battery rules apply once a reading '
        'came (a simulation has none and arms without)',
    )
    battery_cells: int = param(
        4, unit='-', min=1, max=14, doc='cells in series of the LiPo battery (4S)'
    )
    arm_min_cell_voltage_v: float = param(
        3.7,
        unit='V',
        min=0.0,
        min_exclusive=True,
        doc='pre-arm: lowest battery voltage per cell at which arming is accepted '
        '(LiPo nominal 3.7 V)',
    )
    min_cell_voltage_v: float = param(
        3.5,
        unit='V',
        min=0.0,
        min_exclusive=True,
        doc='armed: below this per cell for battery_low_hold_s, motors off (failsafe '
        "battery_low; ArduPilot's default low voltage, 10.5 V for 3S)",
    )
    battery_low_hold_s: float = param(
        10.0,
        unit='s',
        min=0.0,
        doc='how long every battery reading must stay below min_cell_voltage_v before '
        "the trip (the sag of a thrust step is not a flat battery; ArduPilot's "
        'BATT_LOW_TIMER default)',
    )
    battery_timeout_s: float = param(
        2.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='pre-arm freshness of the battery reading',
    )
    imu_calibration_required: bool = param(
        False,
        unit='-',
        doc='the IMU calibration pre-arm check applies before any calibration status came '
        '(the graph sets it with a bridge); false: it applies once a status came',
    )
    arm_min_system_calibration: int = param(
        0, unit='-', min=0, max=3, doc='pre-arm: lowest BNO055 system calibration level (0..3)'
    )
    arm_min_gyro_calibration: int = param(
        3, unit='-', min=0, max=3, doc='pre-arm: lowest BNO055 gyroscope calibration level'
    )
    arm_min_accel_calibration: int = param(
        3,
        unit='-',
        min=0,
        max=3,
        doc='pre-arm: lowest BNO055 accelerometer calibration level (roll and pitch)',
    )
    arm_min_mag_calibration: int = param(
        0,
        unit='-',
        min=0,
        max=3,
        doc='pre-arm: lowest BNO055 magnetometer calibration level (0: a magnetometer next '
        'to ESC currents in a steel pipe is not trusted)',
    )
    mission_timeout_s: float = param(
        0.0,
        unit='s',
        min=0.0,
        doc='once a mission/status came: none for longer than this, motors off (failsafe '
        'mission_stale: the mission node is gone, and with it the pipe pose and the '
        "mission's own failsafes); also the pre-arm freshness of the mission; 0: not checked",
    )

    def __post_init__(self) -> None:
        require(
            self.arm_max_tilt_rad <= self.max_tilt_rad,
            'supervisor.arm_max_tilt_rad',
            self.arm_max_tilt_rad,
            f'must not exceed supervisor.max_tilt_rad = {self.max_tilt_rad}',
        )
        require(
            self.min_cell_voltage_v < self.arm_min_cell_voltage_v,
            'supervisor.min_cell_voltage_v',
            self.min_cell_voltage_v,
            f'must be below supervisor.arm_min_cell_voltage_v = {self.arm_min_cell_voltage_v}',
        )
        require(
            self.lidar_motors_off_timeout_s > self.lidar_timeout_s,
            'supervisor.lidar_motors_off_timeout_s',
            self.lidar_motors_off_timeout_s,
            f'must exceed supervisor.lidar_timeout_s = {self.lidar_timeout_s}',
        )


def estimator_runs(params: DisturbanceEstimatorParams, controller: ControllerParams) -> bool:
    """Whether the disturbance estimator runs: ``disturbance_estimator.enabled``, or the
    controller's ``disturbance_feedforward`` (which needs it)."""
    return bool(params.enabled or controller.disturbance_feedforward)
