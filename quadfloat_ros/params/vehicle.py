# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Configuration sections of the vehicle, its world and its simulation, and their joint checks.

``vehicle``, ``environment``, ``plant`` and :func:`check_wall_contact`, declared with
:mod:`~quadfloat_ros.params.spec`; no rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from quadfloat_ros.params.spec import param, require


@dataclass(frozen=True, kw_only=True)
class VehicleParams:
    """Rigid body, rotors and hull of the Quad-float (floating mode of the paper).

    Frames follow REP 103: ``base_link`` x forward, y left, z up; the world frame
    ``odom`` is z up with the calm water surface at z = 0 when the vehicle floats at
    rest.  See ``docs/model.md`` for the motor numbering and every assumption.
    """

    mass_kg: float = param(
        unit='kg',
        min=0.0,
        min_exclusive=True,
        doc='total mass: frame, 4 motors, ESC, Teensy, battery, pontoon',
    )
    inertia_xx_kg_m2: float = param(
        unit='kg m^2',
        min=0.0,
        min_exclusive=True,
        doc='I_xx of eq. inertia_symetric (diagonal inertia)',
    )
    inertia_yy_kg_m2: float = param(
        unit='kg m^2', min=0.0, min_exclusive=True, doc='I_yy of eq. inertia_symetric'
    )
    inertia_zz_kg_m2: float = param(
        unit='kg m^2', min=0.0, min_exclusive=True, doc='I_zz of eq. inertia_symetric'
    )
    arm_lx_m: float = param(
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='l_x of eq. motor_total: left-right rotor spacing; roll lever l_x/2',
    )
    arm_ly_m: float = param(
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='l_y of eq. motor_total: front-rear rotor spacing; pitch lever l_y/2',
    )
    yaw_torque_per_thrust_m: float = param(
        unit='m', min=0.0, min_exclusive=True, doc='rotor drag torque / thrust (tau_mi = k T_i)'
    )
    motor_thrust_max_n: float = param(
        unit='N',
        min=0.0,
        min_exclusive=True,
        doc='static thrust limit of one RS2205 + 5 inch prop',
    )
    motor_time_constant_s: float = param(
        0.0,
        unit='s',
        min=0.0,
        max=2.0,
        doc='first-order lag of each motor thrust (0: none, the paper model); '
        'docs/model.md, Actuator dynamics',
    )
    motor_delay_s: float = param(
        0.0,
        unit='s',
        min=0.0,
        max=2.0,
        doc='transport delay of each motor thrust (0: none); with the lag it makes the '
        "paper's measured 0.18-0.19 s thrust build-up",
    )
    damping_linear: tuple[float, ...] = param(
        unit='N s/m (x,y,z), N m s/rad (roll,pitch,yaw)',
        min=0.0,
        length=6,
        doc='D = diag[D_X, D_Y, D_Z, D_K, D_M, D_N] of eq. daming_final',
    )
    damping_quadratic: tuple[float, ...] = param(
        [0.0] * 6,
        unit='N s^2/m^2 (x,y,z), N m s^2/rad^2 (roll,pitch,yaw)',
        min=0.0,
        length=6,
        doc="optional quadratic damping |v| v per axis (0 = the paper's model)",
    )
    waterplane_area_m2: float = param(
        unit='m^2',
        min=0.0,
        min_exclusive=True,
        doc='A_wp of eq. restoring_forces: pontoon footprint',
    )
    displaced_volume_m3: float = param(
        0.0,
        unit='m^3',
        min=0.0,
        doc='nabla; 0 = from the weight/buoyancy balance m g = rho g nabla',
    )
    metacentric_height_transverse_m: float = param(
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='GM_T of eq. restoring_forces (> 0, or the hull capsizes)',
    )
    metacentric_height_longitudinal_m: float = param(
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='GM_L of eq. restoring_forces (> 0, or the hull capsizes)',
    )
    water_density_kg_m3: float = param(
        1000.0, unit='kg/m^3', min=0.0, min_exclusive=True, doc='rho: fresh water of the test pool'
    )
    gravity_m_s2: float = param(9.81, unit='m/s^2', min=0.0, min_exclusive=True, doc='g')
    restoring_model: str = param(
        'nonlinear',
        unit='-',
        choices=('nonlinear', 'linear'),
        doc="restoring moments: sin form (nonlinear) or the paper's linear G eta",
    )
    hull_height_m: float = param(
        0.05,
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='pontoon thickness: must exceed the rest draft '
        'm / (rho A_wp); buoyancy stops growing once the '
        'deck is under water',
    )
    water_fade_band_m: float = param(
        0.005,
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='restoring moments and damping fade out linearly over this last part of the '
        'draft before the keel leaves the water (take-off); at most the rest draft',
    )
    hull_radius_m: float = param(
        0.177,
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='radius of the circle about base_link that bounds the vehicle seen from above '
        '(wall contact): 5 inch rotor tips at 0.08 sqrt(2) + 0.0635 = 0.177 m; the '
        'pontoon bar corners reach 0.175 m',
    )

    def __post_init__(self) -> None:
        hover = self.mass_kg * self.gravity_m_s2
        require(
            4.0 * self.motor_thrust_max_n > hover,
            'vehicle.motor_thrust_max_n',
            self.motor_thrust_max_n,
            f'4 motors must lift the weight ({hover:.3f} N): needs > {hover / 4:.3f} N',
        )
        if self.displaced_volume_m3 > 0.0:
            require(
                self.displaced_volume_m3 * self.water_density_kg_m3 >= self.mass_kg * 0.5,
                'vehicle.displaced_volume_m3',
                self.displaced_volume_m3,
                'buoyancy below half the weight: the hull would sink',
            )
        require(
            self.hull_height_m > self.draft_m,
            'vehicle.hull_height_m',
            self.hull_height_m,
            f'must exceed the rest draft m / (rho A_wp) = {self.draft_m:.4f} m '
            '(the deck would be under water at rest)',
        )
        require(
            self.water_fade_band_m <= self.draft_m,
            'vehicle.water_fade_band_m',
            self.water_fade_band_m,
            f'must not exceed the rest draft m / (rho A_wp) = {self.draft_m:.4f} m',
        )

    @property
    def displaced_volume(self) -> float:
        """Displaced volume nabla in m^3 (given, or m / rho)."""
        if self.displaced_volume_m3 > 0.0:
            return self.displaced_volume_m3
        return self.mass_kg / self.water_density_kg_m3

    @property
    def hover_thrust_n(self) -> float:
        """Total thrust that balances the weight, in N."""
        return self.mass_kg * self.gravity_m_s2

    @property
    def draft_m(self) -> float:
        """Rest draft of the wall-sided pontoon, m / (rho A_wp), in m."""
        return self.mass_kg / (self.water_density_kg_m3 * self.waterplane_area_m2)


@dataclass(frozen=True, kw_only=True)
class EnvironmentParams:
    """Where the vehicle floats: the paper's round pool or a straight pipe."""

    geometry: str = param(
        'pool',
        unit='-',
        choices=('pool', 'pipe'),
        doc='pool: vertical round wall; pipe: straight circular pipe '
        'along odom x, partly filled with water',
    )
    pool_diameter_m: float = param(
        1.5,
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='inner diameter of the test pool (paper: 1.5 m)',
    )
    pool_centre_x_m: float = param(0.0, unit='m', doc='pool centre in odom')
    pool_centre_y_m: float = param(0.0, unit='m', doc='pool centre in odom')
    pipe_diameter_m: float = param(
        0.6, unit='m', min=0.0, min_exclusive=True, doc='inner diameter of the pipe'
    )
    pipe_water_depth_m: float = param(
        0.2, unit='m', min=0.0, min_exclusive=True, doc='water depth at the pipe invert'
    )
    pipe_centre_y_m: float = param(
        0.0, unit='m', doc='pipe axis y in odom (axis runs along odom x)'
    )
    pipe_faces_x_m: tuple[float, ...] = param(
        [],
        unit='m',
        doc='pipe only: odom x of the faces across the pipe that the rangers see (its '
        'ends, junction chambers; a mission writes them); none: an endless pipe. '
        'Sensors only: the hull does not touch them',
    )
    start_x_m: float = param(0.0, unit='m', doc='start position in odom')
    start_y_m: float = param(0.0, unit='m', doc='start position in odom')
    start_yaw_rad: float = param(0.0, unit='rad', doc='start heading in odom')
    pool_wall_height_m: float = param(
        0.3,
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='pool wall height above the pool floor (paper: 0.3 m); rays above it see no wall',
    )
    pool_water_depth_m: float = param(
        0.08,
        unit='m',
        min=0.0,
        min_exclusive=True,
        doc='water depth in the pool (paper: 0.08 m); the floor is at z = -depth',
    )
    water_surface_reflects: bool = param(
        True,
        unit='-',
        doc='a downward ray from above the water returns the distance to the surface',
    )
    wall_contact: bool = param(
        True,
        unit='-',
        doc='the hull (vehicle.hull_radius_m) cannot pass the pool '
        'or pipe wall: penalty contact with friction '
        '(docs/model.md); false: the walls exist only for the '
        'sensors',
    )
    wall_stiffness_n_m: float = param(
        2000.0,
        unit='N/m',
        min=0.0,
        min_exclusive=True,
        doc='normal contact stiffness k: 1 mm into the wall pushes back 2 N',
    )
    wall_damping_ratio: float = param(
        1.0,
        unit='-',
        min=0.0,
        doc='normal contact damping c = 2 ratio sqrt(k m) '
        '(the force never pulls); 1 = critical: a '
        'head-on hit rebounds at e^-2 = 0.135 of its speed',
    )
    wall_friction_coefficient: float = param(
        0.5,
        unit='-',
        min=0.0,
        doc='Coulomb coefficient mu of the hull '
        'sliding along the wall (wet foam and '
        'plastic on the pool liner, estimate)',
    )
    wall_friction_viscous_n_s_m: float = param(
        20.0,
        unit='N s/m',
        min=0.0,
        doc='tangential friction -c_t v_t below the '
        'Coulomb limit mu F_n: regularised '
        'Coulomb friction that RK4 integrates '
        'smoothly; 0 = frictionless wall',
    )
    current_speed_m_s: float = param(
        0.0,
        unit='m/s',
        min=0.0,
        max=2.0,
        doc='steady water current (odom): uniform in the pool; in the pipe the '
        'mid-channel surface speed of a power-law profile (docs/model.md, Water current); '
        '0 = still water (the paper)',
    )
    current_direction_rad: float = param(
        0.0,
        unit='rad',
        min=-2.0 * math.pi,
        max=2.0 * math.pi,
        doc='direction the water flows towards, from odom +x counter-clockwise '
        '(pipe: 0 or pi, along its axis, checked)',
    )
    current_gust_std_m_s: float = param(
        0.0,
        unit='m/s',
        min=0.0,
        max=1.0,
        doc='std of the slowly varying part, each horizontal odom axis: '
        'first-order Gauss-Markov noise; 0 = steady',
    )
    current_time_constant_s: float = param(
        10.0,
        unit='s',
        min=0.1,
        doc='correlation time of the slowly varying part (its autocorrelation '
        'is std^2 exp(-lag / time constant))',
    )
    current_seed: int = param(
        1, unit='-', min=0, doc='seed of the slowly varying part of the current'
    )
    current_profile_exponent: float = param(
        7.0,
        unit='-',
        min=1.0,
        max=20.0,
        doc='pipe only: n of the 1/n power-law profile u = u_mid (wall distance / '
        'half-width)^(1/n) across the water surface (7: the classic 1/7 law)',
    )
    waves_enabled: bool = param(
        False,
        unit='-',
        doc="the water surface moves (docs/waves.md): the pool's sloshing modes driven "
        'by the hull, plus ambient waves; the hull feels the slope; false = flat water '
        "(the paper's Assumption 4)",
    )
    waves_hull_coupling: float = param(
        1.0,
        unit='-',
        min=0.0,
        max=10.0,
        doc="pool only: the hull's pressure patch as a fraction of its weight exciting "
        'the modes (1: the weight; 0: no body-induced waves)',
    )
    waves_damping_ratio: float = param(
        0.02,
        unit='-',
        min=0.0,
        max=0.99,
        doc='damping ratio of every sloshing mode (viscous and wall losses; a guess until '
        'a free decay is measured in the pool)',
    )
    waves_ambient_amplitude_m: float = param(
        0.0,
        unit='m',
        min=0.0,
        max=0.05,
        doc='RMS surface elevation of the ambient waves (0: none)',
    )
    waves_ambient_period_s: float = param(
        1.5,
        unit='s',
        min=0.1,
        max=30.0,
        doc='central period of the ambient components (spread over +-20 % when more than one)',
    )
    waves_ambient_direction_rad: float = param(
        0.0,
        unit='rad',
        min=-2.0 * math.pi,
        max=2.0 * math.pi,
        doc='direction the ambient waves travel towards, from odom +x counter-clockwise',
    )
    waves_ambient_components: int = param(
        4, unit='-', min=1, max=64, doc='number of ambient plane-wave components'
    )
    waves_ambient_spread_rad: float = param(
        0.3,
        unit='rad',
        min=0.0,
        max=math.pi,
        doc="half-width of the uniform spread of the components' directions",
    )
    waves_seed: int = param(
        1, unit='-', min=0, doc="seed of the ambient components' phases and directions"
    )

    def __post_init__(self) -> None:
        require(
            self.pipe_water_depth_m < self.pipe_diameter_m,
            'environment.pipe_water_depth_m',
            self.pipe_water_depth_m,
            'must be below the pipe diameter',
        )
        require(
            self.pool_water_depth_m < self.pool_wall_height_m,
            'environment.pool_water_depth_m',
            self.pool_water_depth_m,
            f'must be below environment.pool_wall_height_m = {self.pool_wall_height_m}',
        )
        if self.geometry == 'pool':
            require(
                not self.pipe_faces_x_m,
                'environment.pipe_faces_x_m',
                list(self.pipe_faces_x_m),
                'faces across a pipe need environment.geometry pipe',
            )
            r = math.hypot(
                self.start_x_m - self.pool_centre_x_m, self.start_y_m - self.pool_centre_y_m
            )
            require(
                r < 0.5 * self.pool_diameter_m,
                'environment.start_x_m/start_y_m',
                (self.start_x_m, self.start_y_m),
                f'the start is {r:.3f} m from the pool centre: outside the '
                f'{self.pool_diameter_m} m pool',
            )
        else:
            # Half-width of the water surface of a partly filled circular pipe.
            radius = 0.5 * self.pipe_diameter_m
            half = math.sqrt(max(0.0, radius**2 - (radius - self.pipe_water_depth_m) ** 2))
            require(
                abs(self.start_y_m - self.pipe_centre_y_m) < half,
                'environment.start_y_m',
                self.start_y_m,
                f'outside the {2 * half:.3f} m wide water surface of the pipe',
            )
            require(
                all(math.isfinite(f) for f in self.pipe_faces_x_m)
                and all(b > a for a, b in zip(self.pipe_faces_x_m, self.pipe_faces_x_m[1:])),
                'environment.pipe_faces_x_m',
                list(self.pipe_faces_x_m),
                'must be finite and ascending',
            )
            # A pipe's water flows along its axis (odom x): downstream or upstream.
            require(
                self.current_speed_m_s == 0.0 or abs(math.sin(self.current_direction_rad)) < 1e-6,
                'environment.current_direction_rad',
                self.current_direction_rad,
                'in the pipe the current flows along its axis (odom x): 0 or pi',
            )


@dataclass(frozen=True, kw_only=True)
class PlantParams:
    """Simulated plant: integration, time, command safety."""

    physics_rate_hz: float = param(
        1000.0, unit='Hz', min=10.0, max=100000.0, doc='RK4 step rate of the rigid-body model'
    )
    control_rate_hz: float = param(
        100.0,
        unit='Hz',
        min=1.0,
        max=1000.0,
        doc='sample/command rate of the loop (lockstep tick)',
    )
    mode: str = param(
        'lockstep',
        unit='-',
        choices=('lockstep', 'realtime'),
        doc='lockstep: every node answers every sample, reliable and '
        'transient-local QoS on every edge, exact and deterministic; '
        'realtime: wall clock, best-effort sensors (every node reads it)',
    )
    seed: int = param(1, unit='-', min=0, doc='seed of all sensor noise')
    clock_rate_hz: float = param(
        100.0,
        unit='Hz',
        min=0.0,
        min_exclusive=True,
        doc='/clock rate (at most the control rate: on the first '
        'tick of each period, and at the stop); the control rate '
        'gives a sim-time node now() at every tick; lower is a speed '
        'lever (our nodes work on stamps; a recorder logs by /clock, '
        'so quadfloat sim --record keeps the control rate)',
    )
    lockstep_timeout_s: float = param(
        10.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='lockstep: wall time to wait for the command '
        'answering a sample before the run fails (it '
        'never advances without it)',
    )
    command_timeout_s: float = param(
        0.1,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='sim time after which a held command is stale and the motors go to zero thrust',
    )

    def __post_init__(self) -> None:
        ratio = self.physics_rate_hz / self.control_rate_hz
        require(
            abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
            'plant.physics_rate_hz',
            self.physics_rate_hz,
            f'must be a whole multiple of plant.control_rate_hz = {self.control_rate_hz}',
        )


#: Largest (fastest contact rate) x (RK4 step) that :func:`check_wall_contact` accepts:
#: RK4 is stable to about 2.8, and at 1 its error per step is still small.
WALL_CONTACT_MAX_RATE_DT = 1.0


def check_wall_contact(
    vehicle: VehicleParams, environment: EnvironmentParams, plant: PlantParams
) -> None:
    """Check the rules of the wall contact that span sections.

    With ``environment.wall_contact`` the hull must fit inside the walls and start clear
    of them, and the contact's fastest rate (the larger of the normal spring-damper's
    eigenvalue magnitude and the tangential ``c_t / m``) times the physics step must not
    exceed :data:`WALL_CONTACT_MAX_RATE_DT`.

    :param vehicle: mass and hull radius.
    :param environment: geometry, start pose and contact parameters.
    :param plant: physics rate.
    :raises ConfigError: naming the parameters.
    """
    if not environment.wall_contact:
        return
    m, hull = vehicle.mass_kg, vehicle.hull_radius_m
    if environment.geometry == 'pool':
        room = 0.5 * environment.pool_diameter_m
        clear = room - math.hypot(
            environment.start_x_m - environment.pool_centre_x_m,
            environment.start_y_m - environment.pool_centre_y_m,
        )
        where = f'the pool wall (radius {room:.3f} m)'
        start_key = 'environment.start_x_m/start_y_m'
        start: object = (environment.start_x_m, environment.start_y_m)
    else:
        radius = 0.5 * environment.pipe_diameter_m
        room = math.sqrt(max(0.0, radius**2 - (radius - environment.pipe_water_depth_m) ** 2))
        clear = room - abs(environment.start_y_m - environment.pipe_centre_y_m)
        where = f'the pipe wall at the waterline ({room:.3f} m from the axis)'
        start_key, start = 'environment.start_y_m', environment.start_y_m
    require(
        hull < room,
        'vehicle.hull_radius_m',
        hull,
        f'the hull does not fit inside {where} (environment.wall_contact is on)',
    )
    require(
        clear >= hull,
        start_key,
        start,
        f'the hull (vehicle.hull_radius_m = {hull}) would start {clear:.3f} m from '
        f'{where}: it must start clear of it (environment.wall_contact is on)',
    )
    k, zeta = environment.wall_stiffness_n_m, environment.wall_damping_ratio
    omega = math.sqrt(k / m)
    # Eigenvalues of m s^2 + c s + k: |s| = omega (zeta <= 1), else the faster real root.
    normal = omega if zeta <= 1.0 else omega * (zeta + math.sqrt(zeta * zeta - 1.0))
    rate = max(normal, environment.wall_friction_viscous_n_s_m / m)
    rate_dt = rate / plant.physics_rate_hz
    require(
        rate_dt <= WALL_CONTACT_MAX_RATE_DT,
        'environment.wall_stiffness_n_m',
        k,
        f'with environment.wall_damping_ratio = {zeta}, '
        f'environment.wall_friction_viscous_n_s_m = '
        f'{environment.wall_friction_viscous_n_s_m}, vehicle.mass_kg = {m} and '
        f"plant.physics_rate_hz = {plant.physics_rate_hz} the contact's fastest rate "
        f'{rate:.1f} 1/s times the RK4 step is {rate_dt:.2f}: must be <= '
        f'{WALL_CONTACT_MAX_RATE_DT} (soften the wall or raise the physics rate)',
    )
