# A polite bow: lean forward, hold, come back up.
name: bow
duration: 4.0
fps: 25
action: bow
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.5, pose: bow}
  - {time: 2.3, pose: bow}
  - {time: 4.0, pose: stand}
