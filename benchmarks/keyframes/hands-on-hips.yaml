# Hands on hips, hold, and back.
name: hands-on-hips
duration: 4.5
fps: 25
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.5, pose: hands-on-hips}
  - {time: 2.7, pose: hands-on-hips}
  - {time: 4.5, pose: stand}
