# Servo map of humo20, the bundled 20-joint OP3-class humanoid (XM430-W350 servos).
# IDs follow the ROBOTIS OP3 ID table. Angles in radians, speeds in rad/s, ticks 0..4095
# (2048 = 0 rad). The limits are the robot model's joint ranges (humo20.xml, the ranges a real
# OP3 reaches without hitting itself): the plan is retargeted and checked in these ranges,
# so the streamed motion is the checked one. Checked on load: a limit that differs from the
# model's range by more than 0.001 rad is an error naming this file, the line and the field.
# direction / zero_offset_ticks must be calibrated on each real robot before the first run.
robot: humo20
mjcf: humo20.xml          # the robot model the limits agree with
protocol: 2.0
baudrate: 2000000
control_rate_hz: 125
latency_timer_ms: 16      # U2D2/FTDI default; set the adapter to 1 ms and this to 1 for tight timeouts
approach_speed: 0.4       # rad/s while moving slowly to the first frame
on_end: hold              # a standing robot keeps its final pose; torque_off lets it go limp
defaults:
  model: XM430-W350
  direction: 1
  zero_offset_ticks: 0
  max_speed: 4.0          # rad/s per joint, below the XM430-W350 no-load 4.8 rad/s
  profile_velocity: 0     # goals are streamed every cycle, so no on-servo profile
  profile_acceleration: 0
  return_delay_us: 0      # OP3 setting: answer at once (the factory 500 us would cost 10 ms per read)
joints:
  r_sho_pitch: {id: 1,  lower: -3.0,  upper: 3.0}
  l_sho_pitch: {id: 2,  lower: -3.0,  upper: 3.0}
  r_sho_roll:  {id: 3,  lower: -1.6,  upper: 1.6}
  l_sho_roll:  {id: 4,  lower: -1.6,  upper: 1.6}
  r_el:        {id: 5,  lower: -0.2,  upper: 2.4}
  l_el:        {id: 6,  lower: -2.4,  upper: 0.2}
  r_hip_yaw:   {id: 7,  lower: -0.8,  upper: 0.8}
  l_hip_yaw:   {id: 8,  lower: -0.8,  upper: 0.8}
  r_hip_roll:  {id: 9,  lower: -0.35, upper: 0.8}
  l_hip_roll:  {id: 10, lower: -0.8,  upper: 0.35}
  r_hip_pitch: {id: 11, lower: -0.8,  upper: 1.9}
  l_hip_pitch: {id: 12, lower: -1.9,  upper: 0.8}
  r_knee:      {id: 13, lower: -2.4,  upper: 0.0}
  l_knee:      {id: 14, lower: 0.0,   upper: 2.4}
  r_ank_pitch: {id: 15, lower: -1.3,  upper: 1.3}
  l_ank_pitch: {id: 16, lower: -1.3,  upper: 1.3}
  r_ank_roll:  {id: 17, lower: -0.6,  upper: 0.6}
  l_ank_roll:  {id: 18, lower: -0.6,  upper: 0.6}
  head_pan:    {id: 19, lower: -1.57, upper: 1.57}
  head_tilt:   {id: 20, lower: -1.2,  upper: 0.7}
