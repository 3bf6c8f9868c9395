# A left-hand wave while the right hand reaches forward and comes back.
name: wave-left-reach-right
duration: 5.0
fps: 25
action: wave-left-hand
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.0, pose: wave-left-up, joints: {r_wrist: [0.35, -0.2, 1.15]}}
  - {time: 1.6, pose: wave-left-down}
  - {time: 2.2, pose: wave-left-up}
  - {time: 2.8, pose: wave-left-down, joints: {r_wrist: [0.3, -0.25, 1.0]}}
  - {time: 5.0, pose: stand}
