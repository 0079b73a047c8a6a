# The example inspection mission: sail a flooded pipe, stop at each station, inspect.
# A mission file (not a parameters file): its format and rules are in docs/mission.md,
# its schema in quadfloat_ros/mission/file.py. Distances run along the pipe axis (odom x)
# from the start end; the vehicle sails towards the far end.
mission:
  name: pipe-inspection
  start_distance_m: 0.5          # put in 0.5 m from the start end, on the centre line
  end_action: stop               # stop | return (sail back to the start)
  calibrate_s: 20.0              # first face +90 deg: the left ranger sees the start end
  calibrate_heading_deg: 90.0    # and the thrust that holds it there tells the current
pipe:
  diameter_m: 0.6
  water_depth_m: 0.2             # free surface 2 sqrt(h (D - h)) = 0.566 m wide
  length_m: 10.0
  axis_y_m: 0.0
  junctions_m: []                # only the two ends are faces the rangers can see
current:
  speed_m_s: 0.1                 # mid-channel surface speed
  direction: against             # flows towards the start end, against the vehicle
  estimate_std_m_s: 0.02         # how well the mission knows it before it starts
speeds:
  cruise_m_s: 0.1
  approach_m_s: 0.03
  slow_down_distance_m: 0.5
  turn_rate_deg_s: 20.0
  settle_s: 3.0
  align_hold_s: 1.0              # a dwell begins once the heading stays within 1 deg this long
tolerances:
  lateral_m: 0.05
  heading_deg: 3.0
  along_m: 0.05
  align_heading_deg: 1.0         # (speeds.align_hold_s); the dwell is judged against heading_deg
  along_error_fraction: 0.05     # of the distance sailed since the last face seen
failsafe:
  lateral_time_s: 2.0
  wall_clearance_m: 0.0
  along_std_max_m: 0.3
  hold_time_s: 5.0
stations:
  - distance_m: 2.5
    inspection_headings_deg: [90.0, -90.0]
    dwell_s: 10.0
  - distance_m: 5.0
    inspection_headings_deg: [90.0, -90.0]
    dwell_s: 10.0
  - distance_m: 7.5
    inspection_headings_deg: [90.0, -90.0]
    dwell_s: 10.0
