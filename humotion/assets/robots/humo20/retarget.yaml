# Retarget config for the bundled humo20 (OP3 kinematics, XM430-W350 servos).
# Layout and meaning of every field: humotion/retarget/robot_config.py and docs/retarget.md.
robot: humo20
mjcf: humo20.xml
root_body: body_link
posture_keyframe: stand
posture_weight: 0.02

targets:                       # canonical human joint -> robot frame (site or body)
  pelvis:     {frame: body_link, type: body, position_weight: 30.0, orientation_weight: 10.0, orientation: trunk}
  neck:       {frame: head_pan_link, type: body, position_weight: 0.0}
  head:       {frame: head, type: site, position_weight: 0.2, orientation_weight: 0.3, orientation: head}
  l_shoulder: {frame: l_shoulder_c, type: site, position_weight: 0.0}
  l_elbow:    {frame: l_elbow_c, type: site, position_weight: 1.0}
  l_wrist:    {frame: l_hand, type: site, position_weight: 3.0}
  r_shoulder: {frame: r_shoulder_c, type: site, position_weight: 0.0}
  r_elbow:    {frame: r_elbow_c, type: site, position_weight: 1.0}
  r_wrist:    {frame: r_hand, type: site, position_weight: 3.0}
  l_hip:      {frame: l_hip_c, type: site, position_weight: 0.0}
  l_knee:     {frame: l_knee_c, type: site, position_weight: 1.0}
  l_ankle:    {frame: l_ankle_c, type: site, position_weight: 0.0}
  r_hip:      {frame: r_hip_c, type: site, position_weight: 0.0}
  r_knee:     {frame: r_knee_c, type: site, position_weight: 1.0}
  r_ankle:    {frame: r_ankle_c, type: site, position_weight: 0.0}

sites:                         # extra frames added on load (body frame, metres)
  # joint centres on the limb's centre line (the OP3's link origins sit on servo horns, off it)
  l_shoulder_c: {body: l_sho_roll_link, pos: [-0.019, 0.0, 0.0]}
  r_shoulder_c: {body: r_sho_roll_link, pos: [-0.019, 0.0, 0.0]}
  l_elbow_c: {body: l_el_link, pos: [-0.019, 0.0, 0.0]}
  r_elbow_c: {body: r_el_link, pos: [-0.019, 0.0, 0.0]}
  l_hip_c: {body: l_hip_pitch_link, pos: [0.0, -0.019, 0.0]}
  r_hip_c: {body: r_hip_pitch_link, pos: [0.0, 0.019, 0.0]}
  l_knee_c: {body: l_knee_link, pos: [0.0, -0.019, 0.0]}
  r_knee_c: {body: r_knee_link, pos: [0.0, 0.019, 0.0]}
  l_ankle_c: {body: l_ank_pitch_link, pos: [0.0, -0.019, 0.0]}
  r_ankle_c: {body: r_ank_pitch_link, pos: [0.0, 0.019, 0.0]}

feet:                          # sole-centre sites; pinned flat on z = 0 while the human foot is in contact
  left:  {frame: l_foot, type: site, ankle: l_ankle, toe: l_toe, geoms: [l_foot_long, l_foot_wide], position_weight: 8.0, orientation_weight: 2.0}
  right: {frame: r_foot, type: site, ankle: r_ankle, toe: r_toe, geoms: [r_foot_long, r_foot_wide], position_weight: 8.0, orientation_weight: 2.0}

scale: {torso: auto, head: auto, arms: auto, legs: auto}   # auto: per-bone robot/human length ratio
leg_reach: 0.98   # legs at 98 % of the robot's: a straight human leg gives a knee bent ~0.4 rad, off full extension

velocity_limits: {default: 4.8}   # XM430-W350 no-load speed, 46 rpm, rad/s

# Limits for motions the robot will play (humotion plan; humotion retarget --playback). The servo's
# torque falls with speed (4.1 N m stall, 0 at the 4.8 rad/s no-load speed; humo20.xml models that
# as joint damping 0.85 N m s/rad): at 3.0 rad/s 1.55 N m is left to move the load. 20 rad/s^2 on a
# joint's ~0.05 kg m^2 (mostly the servo's reflected rotor, armature 0.045) takes 1 N m; gravity on
# an arm or a leg takes <= 0.5.
playback:
  velocity_limits: {default: 3.0}       # rad/s
  acceleration_limits: {default: 20.0}  # rad/s^2

collision_pairs:
  - [[l_thigh, l_shin, l_ankle, l_foot_wide], [r_thigh, r_shin, r_ankle, r_foot_wide]]
  - [[l_hip], [r_hip]]   # a side-step brings the hips together (27 frames, 6 mm, before)
  - [[l_forearm, l_upper_arm], [torso, head, l_thigh, l_hip]]
  - [[r_forearm, r_upper_arm], [torso, head, r_thigh, r_hip]]
  - [[l_forearm], [r_forearm]]

actuators:                     # the servos already in humo20.xml, for reference by the sim stage
  default: {kp: 21.1, damping: 0.85, force: 4.1}

contact: {height: 0.05, speed: 0.6}   # human foot contact: within 5 cm of its floor level, slower than 0.6 m/s
