# Overlay on config/quadfloat.yaml: the paper's simulation (Table 1, simulation column).
# Not a configuration by itself: `quadfloat paper` applies these keys to quadfloat.yaml
# (quadfloat_ros.analysis.paper_sim.paper_sim_config_file) and runs the graph with the
# result; every key here must exist there. docs/calibration.md, "Two calibrations".
/**:
  ros__parameters:
    vehicle:
      motor_time_constant_s: 0.0        # the paper's model: thrust acts at once (Assumption 2)
      motor_delay_s: 0.0
      # First calibration (bench/calibrate.py): D_Y fitted to the y step, D_N to the
      # first psi stair of the simulation column.
      damping_linear: [0.06, 0.06, 6.0, 0.07423, 0.07804, 0.01036]
    controller:
      # tuning.design_controller(vehicle, controller, paper.PAPER_DESIGN_TARGETS), no
      # motor model: x/y PM 10.5 deg at 0.333 rad/s, yaw PM 29.1 deg at 4.41 rad/s.
      kp_x: 0.100013531407              # N m/m
      ki_x: 0.000582068895745           # N m/(m s)
      kp_y: 0.0999855906725
      ki_y: 0.000581821006698
      kp_yaw: 0.0911280685205           # N m/rad
      ki_yaw: 0.00703733827363          # N m/(rad s)
