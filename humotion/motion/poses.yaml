# The bundled pose library: named whole-body poses on the canonical skeleton.
#
# Each pose is built from the canonical rest skeleton (a 1.7 m figure at the origin, facing +x,
# feet on the floor) by pointing its limbs. Directions are in the figure's own frame before
# the trunk lean (x forward, y left, z up) and need not be unit length.
#   trunk_pitch: forward lean of everything above the hips, degrees, about the hip line
#   head_pitch:  extra nod of neck -> head, degrees (forward positive)
#   <side>_upper / <side>_fore: shoulder -> elbow and elbow -> wrist directions (side = l or r)
#   knee_bend:   degrees both knees bend, the pelvis lowering to keep the feet on the floor
# Missing fields keep the standing value (arms hanging, upright).
stand: {}
t-pose:
  l_upper: [0, 1, 0]
  l_fore: [0, 1, 0]
  r_upper: [0, -1, 0]
  r_fore: [0, -1, 0]
arms-up:
  l_upper: [0, 0.15, 1]
  l_fore: [0, 0.1, 1]
  r_upper: [0, -0.15, 1]
  r_fore: [0, -0.1, 1]
hands-on-hips:
  l_upper: [-0.2, 0.45, -0.85]
  l_fore: [0.3, -0.5, -0.55]
  r_upper: [-0.2, -0.45, -0.85]
  r_fore: [0.3, 0.5, -0.55]
bow:
  trunk_pitch: 35
  head_pitch: 15
  l_upper: [0.1, 0.1, -1]
  l_fore: [0.15, 0, -1]
  r_upper: [0.1, -0.1, -1]
  r_fore: [0.15, 0, -1]
wave-up:
  r_upper: [0.1, -0.85, 0.5]
  r_fore: [0.1, -0.2, 1]
wave-down:
  r_upper: [0.1, -0.85, 0.5]
  r_fore: [0.1, -0.8, 0.6]
wave-left-up:
  l_upper: [0.1, 0.85, 0.5]
  l_fore: [0.1, 0.2, 1]
wave-left-down:
  l_upper: [0.1, 0.85, 0.5]
  l_fore: [0.1, 0.8, 0.6]
point-left:
  l_upper: [0.3, 1, 0.05]
  l_fore: [0.3, 1, 0.05]
point-right:
  r_upper: [0.3, -1, 0.05]
  r_fore: [0.3, -1, 0.05]
point-forward:
  r_upper: [1, -0.1, 0.05]
  r_fore: [1, 0, 0.05]
raise-right-hand:
  r_upper: [0.1, -0.2, 1]
  r_fore: [0, 0, 1]
raise-left-hand:
  l_upper: [0.1, 0.2, 1]
  l_fore: [0, 0, 1]
crouch:
  knee_bend: 40
  trunk_pitch: 15
  l_upper: [0.5, 0.1, -1]
  r_upper: [0.5, -0.1, -1]
