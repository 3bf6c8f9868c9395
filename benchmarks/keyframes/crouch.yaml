# Crouch down and stand up again.
name: crouch
duration: 4.0
fps: 25
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.8, pose: crouch}
  - {time: 4.0, pose: stand}
