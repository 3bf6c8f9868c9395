# Schema of a servo map (humotion/hardware/servo_map.py validates every map against it).
# Each field: type (str | int | float | map), required, default, min, max, choices, doc.
# Radians for angles, rad/s for speeds, position ticks (XM430: 4096 per turn) for ticks.
top:
  robot: {type: str, required: true, doc: "robot name the map is for"}
  protocol: {type: float, default: 2.0, choices: [2.0], doc: "Dynamixel protocol version"}
  baudrate: {type: int, default: 2000000,
             choices: [9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000], doc: "bus speed, bit/s"}
  control_rate_hz: {type: float, default: 125.0, min: 1.0, max: 1000.0, doc: "streaming rate (OP3: 8 ms cycle)"}
  latency_timer_ms: {type: float, default: 16.0, min: 0.0, max: 255.0,
                     doc: "USB adapter latency timer; the status timeout is bytes + 2 x this + 2 ms"}
  status_timeout_cycles: {type: float, default: 2.0, min: 1.0, max: 100.0,
                          doc: "a status packet is missing after this many control periods (or what bytes + 2 x latency + 2 ms need, if more)"}
  approach_speed: {type: float, default: 0.4, min: 0.01, max: 3.0,
                   doc: "rad/s cap while moving slowly to the first frame"}
  on_end: {type: str, default: hold, choices: [hold, torque_off],
           doc: "at the end, on a stop signal and on a fault: hold the last goal (torque on) or torque off"}
  mjcf: {type: str, default: null,
         doc: "robot model (MJCF), relative to this file; each joint's lower/upper must equal its range (checked on load)"}
  defaults: {type: map, default: {}, doc: "joint fields applied to every joint unless it sets them"}
  joints: {type: map, required: true, doc: "joint name -> servo fields below"}
joint:
  id: {type: int, required: true, min: 0, max: 252, doc: "Dynamixel ID"}
  model: {type: str, default: XM430-W350, choices: [XM430-W350], doc: "servo model"}
  direction: {type: int, default: 1, choices: [1, -1], doc: "+1 if +radians turns the horn to more ticks"}
  zero_offset_ticks: {type: int, default: 0, min: -2048, max: 2048, doc: "ticks added at 0 rad (calibration)"}
  lower: {type: float, required: true, min: -3.1416, max: 3.1416, doc: "joint lower limit, rad"}
  upper: {type: float, required: true, min: -3.1416, max: 3.1416, doc: "joint upper limit, rad"}
  min_ticks: {type: int, default: 0, min: 0, max: 4095, doc: "servo Min Position Limit"}
  max_ticks: {type: int, default: 4095, min: 0, max: 4095, doc: "servo Max Position Limit"}
  max_speed: {type: float, default: 4.0, min: 0.01, max: 10.0, doc: "cap on commanded speed, rad/s"}
  operating_mode: {type: str, default: position, choices: [position], doc: "Operating Mode"}
  profile_velocity: {type: int, default: 0, min: 0, max: 32767, doc: "0.229 rpm units, 0 = none (streamed)"}
  profile_acceleration: {type: int, default: 0, min: 0, max: 32767, doc: "214.577 rev/min^2 units, 0 = none"}
  return_delay_us: {type: int, default: 0, min: 0, max: 508, doc: "Return Delay Time, microseconds"}
