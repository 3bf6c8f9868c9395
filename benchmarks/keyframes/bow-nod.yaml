# A bow with the head raised at the bottom (a pose with one joint overridden).
name: bow-nod
duration: 4.5
fps: 25
action: bow
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.6, pose: bow}
  - {time: 2.4, pose: bow, joints: {head: [0.52, 0.0, 1.45]}}
  - {time: 4.5, pose: stand}
