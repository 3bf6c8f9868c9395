# Raise the left hand, given only as a wrist target at its highest point.
name: raise-hand
duration: 3.0
fps: 25
action: raise-up-left-hand
keys:
  - {time: 0.0, pose: stand}
  - time: 1.5
    joints: {l_wrist: [0.05, 0.25, 1.95]}
  - {time: 3.0, pose: stand}
