# A friendly wave with the right hand: the demo's bundled keyframes.
name: wave
duration: 4.0
fps: 25
action: wave-right-hand
keys:
  - {time: 0.0, pose: stand}
  - {time: 1.0, pose: wave-up}
  - {time: 1.5, pose: wave-down}
  - {time: 2.0, pose: wave-up}
  - {time: 2.5, pose: wave-down}
  - {time: 4.0, pose: stand}
