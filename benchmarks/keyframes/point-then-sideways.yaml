# Point forward with the right arm, then both arms out sideways, then stand.
name: point-then-sideways
duration: 5.0
fps: 25
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.3, pose: point-forward}
  - {time: 2.8, pose: t-pose}
  - {time: 5.0, pose: stand}
