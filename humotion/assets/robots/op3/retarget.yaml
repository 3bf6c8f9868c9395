# Retarget config for MuJoCo Menagerie's ROBOTIS OP3 (../shared/robots/robotis_op3/op3.xml).
# The Menagerie model has no joint ranges: joint_ranges supplies the real OP3's (same as humo20).
# Its collision geoms are unnamed meshes, so collision pairs name bodies (all their geoms).
robot: op3
mjcf: shared:robots/robotis_op3/op3.xml
root_body: body_link
posture_weight: 0.02
posture:                       # the posture task's reference (Menagerie's OP3 has no keyframe): humo20's stand
  l_sho_roll: 1.25
  r_sho_roll: -1.25
  l_el: -0.35
  r_el: 0.35
  l_hip_pitch: -0.35
  r_hip_pitch: 0.35
  l_knee: 0.7
  r_knee: -0.7
  l_ank_pitch: 0.35
  r_ank_pitch: -0.35

targets:
  pelvis:     {frame: body_link, type: body, position_weight: 30.0, orientation_weight: 10.0, orientation: trunk}
  neck:       {frame: head_pan_link, type: body, position_weight: 0.0}
  head:       {frame: head_tilt_link, type: body, position_weight: 0.2, orientation_weight: 0.3, orientation: head}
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

sites:                         # frames the Menagerie file lacks, added on load (body frame, metres)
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
  l_hand: {body: l_el_link, pos: [-0.019, 0.12, 0.003]}
  r_hand: {body: r_el_link, pos: [-0.019, -0.12, 0.003]}
  l_sole: {body: l_ank_roll_link, pos: [0.024, 0.0125, -0.0305]}
  r_sole: {body: r_ank_roll_link, pos: [0.024, -0.0125, -0.0305]}

feet:
  left:  {frame: l_sole, type: site, ankle: l_ankle, toe: l_toe, geoms: [l_ank_roll_link], position_weight: 8.0, orientation_weight: 2.0}
  right: {frame: r_sole, type: site, ankle: r_ankle, toe: r_toe, geoms: [r_ank_roll_link], position_weight: 8.0, orientation_weight: 2.0}

scale: {torso: auto, head: auto, arms: auto, legs: auto}
leg_reach: 0.98   # legs at 98 % of the robot's: a straight human leg gives a knee bent ~0.4 rad, off full extension

joint_ranges:
  head_pan: [-1.57, 1.57]
  head_tilt: [-1.2, 0.7]
  l_sho_pitch: [-3.0, 3.0]
  r_sho_pitch: [-3.0, 3.0]
  l_sho_roll: [-1.6, 1.6]
  r_sho_roll: [-1.6, 1.6]
  l_el: [-2.4, 0.2]
  r_el: [-0.2, 2.4]
  l_hip_yaw: [-0.8, 0.8]
  r_hip_yaw: [-0.8, 0.8]
  l_hip_roll: [-0.8, 0.35]
  r_hip_roll: [-0.35, 0.8]
  l_hip_pitch: [-1.9, 0.8]
  r_hip_pitch: [-0.8, 1.9]
  l_knee: [0.0, 2.4]
  r_knee: [-2.4, 0.0]
  l_ank_pitch: [-1.3, 1.3]
  r_ank_pitch: [-1.3, 1.3]
  l_ank_roll: [-0.6, 0.6]
  r_ank_roll: [-0.6, 0.6]

velocity_limits: {default: 4.8}   # XM430-W350 no-load speed, 46 rpm, rad/s

# Limits for motions the robot will play (humotion plan; humotion retarget --playback). The servo's
# torque falls with speed (4.1 N m stall, 0 at the 4.8 rad/s no-load speed; the same XM430 servos
# as humo20, see humo20.xml): at 3.0 rad/s 1.55 N m is left to move the load. 20 rad/s^2 on a
# joint's ~0.05 kg m^2 (mostly the servo's reflected rotor, armature 0.045) takes 1 N m; gravity on
# an arm or a leg takes <= 0.5.
playback:
  velocity_limits: {default: 3.0}       # rad/s
  acceleration_limits: {default: 20.0}  # rad/s^2

collision_pairs:
  - [[l_hip_pitch_link, l_knee_link, l_ank_pitch_link, l_ank_roll_link], [r_hip_pitch_link, r_knee_link, r_ank_pitch_link, r_ank_roll_link]]
  - [[l_hip_roll_link], [r_hip_roll_link]]   # a side-step brings the hips together (21 frames, 6 mm, before)
  - [[l_sho_roll_link, l_el_link], [l_hip_roll_link, l_hip_pitch_link]]
  - [[r_sho_roll_link, r_el_link], [r_hip_roll_link, r_hip_pitch_link]]
  - [[l_el_link], [r_el_link]]
  - [[l_el_link], [body_link, head_tilt_link]]   # a clap's forearm across the chest (51 mm clear at stand)
  - [[r_el_link], [body_link, head_tilt_link]]

actuators:
  default: {kp: 21.1, damping: 1.084, force: 4.1}
