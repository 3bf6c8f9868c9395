# Two claps in front of the chest: wrists together, apart, together, then back to stand.
name: clap
duration: 5.0
fps: 25
keys:
  - {time: 0.0, pose: stand}
  - time: 1.2
    joints: {l_wrist: [0.32, 0.03, 1.28], r_wrist: [0.32, -0.03, 1.28]}
  - time: 2.0
    joints: {l_wrist: [0.26, 0.32, 1.30], r_wrist: [0.26, -0.32, 1.30]}
  - time: 2.8
    joints: {l_wrist: [0.32, 0.03, 1.28], r_wrist: [0.32, -0.03, 1.28]}
  - {time: 5.0, pose: stand}
