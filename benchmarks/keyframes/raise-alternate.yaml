# Raise the right hand, then the left, then stand.
name: raise-alternate
duration: 5.0
fps: 25
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.3, pose: raise-right-hand}
  - {time: 2.6, pose: raise-left-hand}
  - {time: 5.0, pose: stand}
