# Both arms up, down, up again, then stand.
name: arms-up-down
duration: 5.0
fps: 25
action: raise-up-both-hands
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.2, pose: arms-up}
  - {time: 2.2, pose: stand}
  - {time: 3.4, pose: arms-up}
  - {time: 5.0, pose: stand}
