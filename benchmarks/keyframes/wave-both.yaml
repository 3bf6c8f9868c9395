# Wave with the right hand, then with the left (a pose library wave on each side).
name: wave-both
duration: 5.5
fps: 25
action: wave-both-hands
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.0, pose: wave-up}
  - {time: 1.5, pose: wave-down}
  - {time: 2.5, pose: wave-left-up}
  - {time: 3.0, pose: wave-left-down}
  - {time: 5.5, pose: stand}
