# Thresholds of the physics check (humotion.sim.settings reads and validates this file).
# Units: metres, radians, seconds, newton metres.

# Support and balance
contact_height_m: 0.012        # a foot point this close to the floor (or lower) supports the robot
com_margin_m: 0.0              # the CoM projection must stay at least this far inside the polygon
zmp_margin_m: -0.01            # the ZMP may sit this far outside the polygon edge (finite-difference noise)
zmp_outside_max_s: 0.1         # ... and beyond that for at most this long
zmp_smoothing_s: 0.15          # Savitzky-Golay window on the CoM before differentiating it (0: none)

# Feasibility
torque_ratio_max: 1.0          # |inverse-dynamics torque| / actuator force limit
torque_smoothing_s: 0.1        # Savitzky-Golay window on the plan before inverse dynamics (servo bandwidth)
speed_ratio_max: 1.0           # |joint speed| / servo speed limit (0.1% tolerance for plans clamped at it)
default_velocity_limit: 6.0    # rad/s, where neither the robot config nor the MJCF gives one
floor_penetration_m: 0.008     # deeper than this into the floor fails
self_penetration_m: 0.004      # deeper than this between two robot geoms fails

# Dynamic playback and fall detection
servo_rate_hz: 100.0           # servo targets (interpolated between plan frames) are updated at this rate
fall_tilt_rad: 0.7             # root (torso/pelvis) tilt off the plan's tilt
fall_height_fraction: 0.6      # root height below this fraction of the planned root height
floor_touch_settle_s: 0.0      # non-foot floor contact is ignored before this time

# Actuators added to an MJCF that has none (used only where the robot config gives no kp/force)
kp_per_kg: 7.0                 # position gain, N m/rad per kg of robot mass
force_per_kg: 1.7              # force limit, N m per kg of robot mass
kv_ratio: 0.05                 # damping gain as a fraction of kp
armature: 0.02                 # rotor inertia, kg m^2, given to joints that have none

# Repair
repair:
  support_shrink_m: 0.025      # CoM target kept this far inside the support polygon (servo compliance)
  ik_iterations: 30
  ik_dt: 0.05
  com_cost: 20.0
  foot_cost: 50.0
  posture_cost: 0.5
  max_rounds: 6
  stretch_factor: 1.5          # each round slows offending segments by this factor more
  max_stretch: 4.0             # ... up to this many times slower than planned
  stretch_pad_s: 0.25          # segments widen by this much on each side
  hold_fraction: 0.85          # a pose a joint cannot hold (spine, arms) is eased until it needs this much of its limit
  hold_cost: 10.0              # weight of that holding-torque task (its error: the excess, in units of the limit)

# Fidelity: does the plan do what its keys ask? (humotion.sim.fidelity)
fidelity:
  limb_direction_deg: 15.0     # at a key: shoulder->wrist, hip->ankle, pelvis->head within this of the key's
  hand_error_m: 0.03           # at a key: a hand within this of its target (after the retarget scaling)
  final_joint_rad: 0.1         # the last frame within this of the last key's IK solution, every joint
  max_stretch: 1.25            # the plan may take at most this many times the asked duration (--max-stretch)
  tracking_direction_deg_mean: 25.0   # between keys: mean limb direction error against the synthesized human
  reachable_error_m: 0.02      # a key whose best IK solution misses a hand by more is out of reach ...
  reachable_direction_deg: 5.0 # ... or a limb direction by more: the nearest reachable pose is judged instead
  reachable_max_error_m: 0.10  # a nearest reachable pose farther than this from the key's hand ...
  reachable_max_direction_deg: 30.0  # ... or limb direction is not that key any more: unfaithful
