"""humotion.hardware: stream a RobotMotion to Dynamixel servos (Protocol 2.0).

Modules, one concept each:

- ``protocol``: packets byte for byte (header, CRC-16 0x8005, byte stuffing, parsing).
- ``control_table``: XM430-W350 register addresses, sizes, defaults.
- ``servo_map``: the YAML servo map (joint -> ID, direction, offset, model, limits), validated.
- ``units``: radians <-> ticks with clamping to every limit.
- ``link``: ``ServoLink`` on the official dynamixel_sdk, ``DryRunLink`` that opens no port.
- ``safety``: ``GoalLimiter``, limits and per-cycle speed cap on every goal.
- ``timing``: drift-free clocks, period statistics, no garbage-collector pauses in the loop.
- ``cycle_stats``: ``CycleStats``, the report's figures in memory that does not grow.
- ``signals``: ``StopSignals``, SIGINT / SIGTERM / SIGHUP all lead to the safe stop.
- ``stream``: ``stream_motion(robot_motion, target) -> StreamReport``, the API the pipeline calls.
- ``virtual_servo``: ``VirtualServo``, one emulated XM430 (control table, motor model).
- ``virtual_bus``: ``VirtualServoBus``, a chain of them on a pty or a socket, with fault
  injection and a modelled adapter latency; ``VirtualBusProcess`` runs one in a child process.
- ``cli``: ``humotion stream``.
"""
