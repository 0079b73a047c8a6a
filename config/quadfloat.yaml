# Quad-float configuration: one file for the whole stack.
# It is a ROS 2 parameters file (every node reads the keys it declares through
# `--ros-args --params-file`), and quadfloat_ros.params.load_config reads and
# validates the same text for the pure-Python core. Units are in the key names; the
# schema (units, ranges, one-line docs) is quadfloat_ros/params/ (spec.py, vehicle.py).
# docs/model.md justifies each vehicle value.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 0.8319                   # parts list: docs/calibration.md (bench/calibrate.py)
      inertia_xx_kg_m2: 0.002593        # mass layout about the CG (docs/calibration.md)
      inertia_yy_kg_m2: 0.002866
      inertia_zz_kg_m2: 0.004049
      arm_lx_m: 0.16                    # 225 mm X frame: rotor spacing left-right
      arm_ly_m: 0.16                    # rotor spacing front-rear
      yaw_torque_per_thrust_m: 0.016    # 5" prop drag torque / thrust
      motor_thrust_max_n: 8.0           # RS2205-2600KV, 5" prop, 4S static thrust
      motor_time_constant_s: 0.05       # thrust lag + delay = the paper's measured 0.185 s
      motor_delay_s: 0.135              # (docs/model.md, Actuator dynamics)
      # D_X D_Y D_Z D_K D_M D_N: D_Y = D_X and D_N fitted to Table 1's experiment with the
      # motors on (bench/calibrate_experiment.py); the simulation's are in paper-sim.yaml
      damping_linear: [0.12, 0.12, 6.0, 0.07423, 0.07804, 0.0712]
      damping_quadratic: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      waterplane_area_m2: 0.04797       # 50 mm Styrofoam X: two 340 x 80 mm bars, diagonals
      displaced_volume_m3: 0.0          # 0 = from m g = rho g nabla
      metacentric_height_transverse_m: 0.2604   # KB + I_wp/nabla - KG (docs/calibration.md)
      metacentric_height_longitudinal_m: 0.2604
      water_density_kg_m3: 1000.0
      gravity_m_s2: 9.81
      restoring_model: nonlinear
      hull_height_m: 0.05               # 50 mm Styrofoam sheet; rest draft m/(rho A_wp) = 17.3 mm
      water_fade_band_m: 0.005          # take-off: water moments/damping fade over the last 5 mm
      hull_radius_m: 0.177              # plan-view bound: rotor tips 0.08 sqrt(2) + 0.0635 m
    environment:
      geometry: pool
      pool_diameter_m: 1.5
      pool_centre_x_m: 0.0
      pool_centre_y_m: 0.0
      pipe_diameter_m: 0.6
      pipe_water_depth_m: 0.2
      pipe_centre_y_m: 0.0
      start_x_m: 0.0
      start_y_m: 0.0
      start_yaw_rad: 0.0
      pool_wall_height_m: 0.3           # paper: wall 0.3 m
      pool_water_depth_m: 0.08          # paper: water 0.08 m deep
      water_surface_reflects: true      # a LiDAR tilted down ranges to the water
      wall_contact: true                # the hull stops at the wall (docs/model.md, Wall contact)
      wall_stiffness_n_m: 2000.0        # sqrt(k/m) = 49 rad/s: omega dt = 0.25 at 200 Hz
      wall_damping_ratio: 1.0           # critical: rebounds at e^-2 = 0.135 of the hit speed
      wall_friction_coefficient: 0.5    # Coulomb mu, wet foam/plastic on the liner (estimate)
      wall_friction_viscous_n_s_m: 20.0 # below mu F_n: -c_t v_t (c_t/m dt = 0.12)
      current_speed_m_s: 0.0            # still water (the paper's Assumption 4)
      current_direction_rad: 0.0        # towards odom +x
      current_gust_std_m_s: 0.0         # no slowly varying part
      current_time_constant_s: 10.0     # Gauss-Markov correlation time
      current_seed: 1
      current_profile_exponent: 7.0     # pipe: 1/7 power law across the surface
      waves_enabled: false              # flat water (Assumption 4); docs/waves.md
      waves_hull_coupling: 1.0          # the hull's weight as a moving pressure patch
      waves_damping_ratio: 0.02         # per sloshing mode (a guess: no measured decay)
      waves_ambient_amplitude_m: 0.0    # RMS elevation of the ambient waves: none
      waves_ambient_period_s: 1.5
      waves_ambient_direction_rad: 0.0  # travelling towards odom +x
      waves_ambient_components: 4
      waves_ambient_spread_rad: 0.3
      waves_seed: 1
    imu:
      rate_hz: 100.0
      frame_id: imu_link
      mounting_rpy_rad: [0.0, 0.0, 0.0]
      gyro_noise_std_rad_s: 0.002
      gyro_bias_rad_s: [0.0, 0.0, 0.0]
      accel_noise_std_m_s2: 0.02
      accel_bias_m_s2: [0.0, 0.0, 0.0]
      orientation_noise_std_rad: 0.002
      orientation_quantum_rad: 0.0010908307824964560   # 1/16 degree (BNO055 Euler LSB)
      gyro_quantum_rad_s: 0.0010908307824964560        # 1/16 dps
      accel_quantum_m_s2: 0.01          # 1 mg
      gyro_range_rad_s: 34.906585039886590             # 2000 dps
      accel_range_m_s2: 39.2266         # 4 g
    lidar:
      rate_hz: 33.0
      field_of_view_rad: 0.44
      min_range_m: 0.03
      max_range_m: 2.0
      noise_std_m: 0.003
      quantum_m: 0.001
      front_offset_m: [0.1, 0.0, 0.07]   # on the electronics box, 7 cm above the waterline
      left_offset_m: [0.0, 0.1, 0.07]    # so a 0.1 rad tilt still sees the wall, not the water
      beam_model: central               # axis ray; cone_min: nearest over the cone (both inverted)
      cone_rays: 8
    plant:
      physics_rate_hz: 200.0            # RK4; roll 28.6 rad/s: omega dt = 0.14 (wall contact: 0.25)
      control_rate_hz: 100.0
      mode: lockstep
      seed: 1
      clock_rate_hz: 100.0              # /clock every control tick; 10: the speed lever
      lockstep_timeout_s: 10.0
      command_timeout_s: 0.1
    controller:
      rate_hz: 100.0
      base_thrust_n: 2.0
      # Gains = tuning.design_controller(vehicle, controller, paper.EXPERIMENT_DESIGN_TARGETS,
      # actuator=tuning.vehicle_actuator(vehicle)) (docs/calibration.md; test_paper_targets
      # checks it): designed with the motors, response times 6 s (x/y, PM 60 given up:
      # 18.2 deg at 0.333 rad/s) and 0.516 s (yaw, PM 36.7 deg at 3.87 rad/s).
      kp_x: 0.107007773569              # N m/m
      ki_x: 0.000624212012486           # N m/(m s)
      kp_y: 0.107008537173
      ki_y: 0.000624216466844
      kp_yaw: 0.287670203679            # N m/rad
      ki_yaw: 4.13591088281e-05         # N m/(rad s)
      torque_limit_roll_pitch_n_m: 0.3
      torque_limit_yaw_n_m: 0.05
      sensor_timeout_s: 0.2
      disturbance_feedforward: false    # the estimator's force as feed-forward (docs/disturbances.md)
      integral_frame: body              # x/y integrals held in body (the paper) or odom (docs/control.md)
    disturbance_estimator:              # Kalman filter of the force on x, y, yaw (docs/disturbances.md)
      enabled: false                    # the node starts when enabled or with the feed-forward
      tilt_source: model                # asin(tau / K) of the lagged torques; imu: noisier
      position_std_m: 0.003             # = lidar.noise_std_m
      acceleration_std_m_s2: 0.005      # tuned with bench/bench_disturbance.py (docs/disturbances.md)
      force_rate_std_n_s: 0.02
      heading_std_rad: 0.003            # IMU orientation noise and its 1/16 degree step
      angular_acceleration_std_rad_s2: 0.05
      torque_rate_std_n_m_s: 0.0002     # no yaw disturbance expected: a quiet heading
    mixer:
      saturation_policy: prioritise_attitude
    scenario:                           # reference signals (docs/control.md)
      y_step_time_s: 5.0                # eq. y_step: t_step
      y_step_size_m: 0.1                # eq. y_step: 0.1 m
      y_step_duration_s: 200.0          # paper's y settling time is 148 s
      psi_stair_rad: 0.1745             # eq. psi_step: 10 degree stairs
      psi_stair_period_s: 5.0           # eq. psi_step: 5 s per stair
      psi_n_stairs: 4
      impulse_start_s: 1.0
      impulse_duration_s: 1.5           # model validation: 1.5 s pulses
      impulse_roll_torque_n_m: 0.1
      impulse_pitch_torque_n_m: 0.1
      impulse_yaw_torque_n_m: 0.005
      impulse_thrust_n: 2.0             # = controller.base_thrust_n
      impulse_run_duration_s: 10.0
      hold_duration_s: 30.0
    supervisor:                         # arming, e-stop, failsafes (docs/supervisor.md)
      auto_arm: true                    # sim bringup: arm once the pre-arm checks pass; false on the vehicle
      max_tilt_rad: 0.3                 # paper: unstable above 0.3 rad -> motors off on that sample
      arm_max_tilt_rad: 0.1             # pre-arm attitude limit (floating at rest: < 0.01 rad)
      imu_timeout_s: 0.1                # 10 samples of the 100 Hz IMU -> motors off
      lidar_timeout_s: 0.2              # = controller.sensor_timeout_s -> position loop off
      lidar_motors_off_timeout_s: 2.0   # then motors off (the hull floats, level by itself)
      bounds_margin_m: 0.02             # hull past the wall in the estimate (~7 sigma of the LiDAR)
      bounds_timeout_s: 0.1             # ~3 LiDAR samples outside -> motors off
      command_timeout_s: 0.1            # = plant.command_timeout_s
      battery_required: false           # a bridge in the graph sets it (quadfloat sim, launch file)
      battery_cells: 4                  # 4S LiPo
      arm_min_cell_voltage_v: 3.7       # pre-arm: LiPo nominal, at rest
      min_cell_voltage_v: 3.5           # armed: below this for battery_low_hold_s -> motors off
      battery_low_hold_s: 10.0          # ArduPilot's BATT_LOW_TIMER: thrust-step sag is no flat battery
      battery_timeout_s: 2.0            # pre-arm freshness of the battery reading
      imu_calibration_required: false   # a bridge in the graph sets it
      arm_min_system_calibration: 0     # BNO055 CALIB_STAT levels 0..3 for arming
      arm_min_gyro_calibration: 3
      arm_min_accel_calibration: 3      # roll and pitch come from it
      arm_min_mag_calibration: 0        # a magnetometer next to ESC currents is not trusted
      mission_timeout_s: 0.2            # once a mission/status came: = lidar_timeout_s -> motors off
    diagnostics:                        # /diagnostics of every node (docs/supervisor.md)
      period_s: 1.0                     # wall time: 1 Hz for a person, whatever the sim speed
      window_s: 1.0                     # sim time over which rates are measured
      rate_warn_fraction: 0.9           # a topic at <= 90 % of its rate: WARN
      rate_error_fraction: 0.5          # <= 50 %: ERROR
      fault_warn_per_s: 1.0             # one fault in the window: WARN
      fault_error_per_s: 10.0           # 10 % of the 100 Hz ticks: ERROR
    frames:                             # frame ids (README: Frames)
      prefix: ''                        # e.g. 'qf1/'; quadfloat sim --namespace /qf1 sets qf1/
    view:                               # live Foxglove view: quadfloat view (docs/view.md)
      host: 127.0.0.1                   # this machine only; 0.0.0.0 for every interface
      port: 8765                        # Foxglove's default WebSocket port
      scene_rate_hz: 20.0               # wall clock: smooth to the eye, ~2 % of a core
      thrust_arrow_m_per_n: 0.1         # 0.5 N per motor (the paper's 2 N) -> 5 cm arrows
      max_rate_hz: 50.0                 # per topic, wall clock: smooth plots, light on the graph
    teensy:                             # the serial bridge to the vehicle (docs/teensy_protocol.md)
      port: /dev/ttyACM0                # better: /dev/serial/by-id/usb-Teensyduino_USB_Serial_...
      baud: 115200                      # ignored by the Teensy's USB serial
      link_timeout_s: 0.3               # 30 IMU samples missing -> link down
      heartbeat_period_s: 0.1           # 10 Hz each way
      hello_period_s: 1.0
      reconnect_period_s: 0.5           # unplugged: retry the port twice a second
      handshake_timeout_s: 3.0          # configure: the Teensy's HELLO within this, or FAILURE
      clock_window_s: 20.0              # clock fit: 20 s of Teensy time
      clock_bin_s: 0.5                  # least-delayed sample of each 0.5 s
      # Sent to the Teensy at each handshake (THRUST_CURVE): it refuses to arm until it has
      # one. A model (T = 8 N x^2), not the motors: replace both lines with the output of
      # `quadfloat teensy fit-curve STAND.csv --write` (firmware/teensy/README.md).
      thrust_curve_pulse_us: [1000.0, 1100.0, 1200.0, 1300.0, 1400.0, 1500.0, 1600.0, 1700.0, 1800.0, 1900.0, 2000.0]
      thrust_curve_thrust_n: [0.0, 0.08, 0.32, 0.72, 1.28, 2.0, 2.88, 3.92, 5.12, 6.48, 8.0]
      imu_fusion: ndof                  # or imuplus: no magnetometer (SENSOR_CONFIG)
