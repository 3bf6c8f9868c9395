# Point to the right, then to the left.
name: point
duration: 5.0
fps: 25
action: guide
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.2, pose: point-right}
  - {time: 2.2, pose: stand}
  - {time: 3.4, pose: point-left}
  - {time: 5.0, pose: stand}
