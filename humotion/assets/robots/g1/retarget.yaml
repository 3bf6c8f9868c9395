# Retarget config for the Unitree G1, 29 DoF (../shared/robots/unitree_g1/g1.xml; no actuators).
robot: g1
mjcf: shared:robots/unitree_g1/g1.xml
root_body: pelvis
posture_weight: 0.05

targets:
  pelvis:     {frame: pelvis, type: body, position_weight: 2.0, orientation_weight: 1.0, orientation: pelvis}
  chest:      {frame: torso_link, type: body, position_weight: 0.5, orientation_weight: 0.5, orientation: torso}
  head:       {frame: head_collision, type: geom, position_weight: 0.2}
  l_shoulder: {frame: left_shoulder_pitch_link, type: body, position_weight: 0.0}
  l_elbow:    {frame: left_elbow_link, type: body, position_weight: 1.0}
  l_wrist:    {frame: left_wrist_roll_link, type: body, position_weight: 3.0, orientation_weight: 0.1, orientation: hand}
  r_shoulder: {frame: right_shoulder_pitch_link, type: body, position_weight: 0.0}
  r_elbow:    {frame: right_elbow_link, type: body, position_weight: 1.0}
  r_wrist:    {frame: right_wrist_roll_link, type: body, position_weight: 3.0, orientation_weight: 0.1, orientation: hand}
  l_hip:      {frame: left_hip_pitch_link, type: body, position_weight: 0.0}
  l_knee:     {frame: left_knee_link, type: body, position_weight: 1.0}
  l_ankle:    {frame: left_ankle_roll_link, type: body, position_weight: 0.0}
  r_hip:      {frame: right_hip_pitch_link, type: body, position_weight: 0.0}
  r_knee:     {frame: right_knee_link, type: body, position_weight: 1.0}
  r_ankle:    {frame: right_ankle_roll_link, type: body, position_weight: 0.0}

feet:
  left:  {frame: left_foot, type: site, ankle: l_ankle, toe: l_toe, position_weight: 8.0, orientation_weight: 2.0,
          geoms: [left_foot1_collision, left_foot2_collision, left_foot3_collision, left_foot4_collision,
                  left_foot5_collision, left_foot6_collision, left_foot7_collision]}
  right: {frame: right_foot, type: site, ankle: r_ankle, toe: r_toe, position_weight: 8.0, orientation_weight: 2.0,
          geoms: [right_foot1_collision, right_foot2_collision, right_foot3_collision, right_foot4_collision,
                  right_foot5_collision, right_foot6_collision, right_foot7_collision]}

scale: {torso: auto, head: auto, arms: auto, legs: auto}

# Motor speed limits (rad/s), conservative figures for the G1's joint motors.
velocity_limits:
  default: 20.0
  left_ankle_pitch_joint: 30.0
  left_ankle_roll_joint: 30.0
  right_ankle_pitch_joint: 30.0
  right_ankle_roll_joint: 30.0

collision_pairs:
  - [[left_thigh_collision, left_shin_collision, left_linkage_brace_collision, left_foot4_collision],
     [right_thigh_collision, right_shin_collision, right_linkage_brace_collision, right_foot4_collision]]
  - [[left_elbow_yaw_collision, left_wrist_collision, left_hand_collision], [torso_collision, head_collision, pelvis_collision, left_thigh_collision, left_hip_collision]]
  - [[right_elbow_yaw_collision, right_wrist_collision, right_hand_collision], [torso_collision, head_collision, pelvis_collision, right_thigh_collision, right_hip_collision]]
  - [[left_elbow_yaw_collision, left_wrist_collision, left_hand_collision], [right_elbow_yaw_collision, right_wrist_collision, right_hand_collision]]
  # An arm raised across the head (a sway with the hands clasped overhead) swings the upper arm onto the
  # torso; 22 mm clear standing.
  - [[left_shoulder_yaw_collision], [torso_collision, head_collision]]
  - [[right_shoulder_yaw_collision], [torso_collision, head_collision]]
  # The hands reach 23 cm past the wrists: across the body they meet the other thigh.
  - [[left_wrist_collision, left_hand_collision], [right_thigh_collision, right_hip_collision]]
  - [[right_wrist_collision, right_hand_collision], [left_thigh_collision, left_hip_collision]]

# Position servos the physics check adds (the MJCF has none): kp N m/rad, damping (kv) N m s/rad,
# force = torque clamp N m. Forces are the G1's published peak torques (29-DoF URDF effort limits).
# Playback has no balance controller, so the leg and waist servos alone hold the 33 kg body on its
# plan: kp > m g h / 2 ~ 110 per ankle just not to topple (the old kp 30 fell after 1.6 s standing),
# and servo give still tipped plans with 3-5 cm CoM margin below kp ~800. kp 1000 sits above that
# knee (360 of the 383 Bandai gestures stay up, benchmarks/sim_gestures.py --robot g1 --no-repair;
# none with the old gains); the torque clamp, not kp, bounds what a servo does. kv = 0.05 kp
# (damping ratio ~0.3 for an ankle in stance, 0.8-1 for a swinging hip); arms and wrists lightly
# damped (0.35-0.65) so a wave does not lag. Stable at the check's 2 ms step.
actuators:
  default: {kp: 200.0, damping: 4.0, force: 25.0}          # shoulders, elbows
  joints:
    left_hip_pitch_joint: {kp: 1000.0, damping: 50.0, force: 88.0}
    right_hip_pitch_joint: {kp: 1000.0, damping: 50.0, force: 88.0}
    left_hip_roll_joint: {kp: 1000.0, damping: 50.0, force: 88.0}
    right_hip_roll_joint: {kp: 1000.0, damping: 50.0, force: 88.0}
    left_hip_yaw_joint: {kp: 1000.0, damping: 50.0, force: 88.0}
    right_hip_yaw_joint: {kp: 1000.0, damping: 50.0, force: 88.0}
    left_knee_joint: {kp: 1000.0, damping: 50.0, force: 139.0}
    right_knee_joint: {kp: 1000.0, damping: 50.0, force: 139.0}
    left_ankle_pitch_joint: {kp: 1000.0, damping: 50.0, force: 50.0}
    right_ankle_pitch_joint: {kp: 1000.0, damping: 50.0, force: 50.0}
    left_ankle_roll_joint: {kp: 1000.0, damping: 50.0, force: 50.0}
    right_ankle_roll_joint: {kp: 1000.0, damping: 50.0, force: 50.0}
    waist_yaw_joint: {kp: 1000.0, damping: 50.0, force: 88.0}
    waist_roll_joint: {kp: 1000.0, damping: 50.0, force: 50.0}
    waist_pitch_joint: {kp: 1000.0, damping: 50.0, force: 50.0}
    left_wrist_roll_joint: {kp: 40.0, damping: 1.0, force: 25.0}
    right_wrist_roll_joint: {kp: 40.0, damping: 1.0, force: 25.0}
    left_wrist_pitch_joint: {kp: 20.0, damping: 0.5, force: 5.0}
    right_wrist_pitch_joint: {kp: 20.0, damping: 0.5, force: 5.0}
    left_wrist_yaw_joint: {kp: 20.0, damping: 0.5, force: 5.0}
    right_wrist_yaw_joint: {kp: 20.0, damping: 0.5, force: 5.0}

# The G1's fast motors move a leg several cm per frame: watch collision pairs from 10 cm.
ik: {damping: 0.01, collision_distance: 0.10, collision_margin: 0.02}
