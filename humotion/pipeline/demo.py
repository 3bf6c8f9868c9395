"""``humotion demo``: the whole pipeline on bundled files, into one output folder.

Bundled keyframes (a wave) -> plan on the bundled humo20 robot (model synthesis, retarget,
physics check, report) -> a stream of the plan over the virtual Protocol 2.0 servo bus
through the real dynamixel-sdk.
"""

from __future__ import annotations

import time
from pathlib import Path

from humotion.pipeline.summary import print_table


def demo(out, *, keyframes, samples: int = 4, robot: str = "humo20") -> int:
    """Run the demo; returns the exit code: 0 when the plan is safe in physics and streamed
    cleanly. Its verdict (passed, or unfaithful: e.g. slower than the keys ask) leads the
    printed summary; an unsafe plan is not streamed and exits 1."""
    from humotion.hardware.stream import stream_motion
    from humotion.pipeline.planner import plan
    from humotion.retarget.robots import load_robot

    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rob = load_robot(robot)
    print(f"[1/2] planning {Path(keyframes).name} on {rob.name} with {samples} candidates")
    result = plan(keyframes, rob, samples=samples, out=out)
    extra = {}
    if result.safe:
        print("[2/2] streaming the plan over the virtual servo bus (dynamixel-sdk, Protocol 2.0)")
        # A dry run on a shared machine may fall below the asked rate: say so, do not fail on it.
        report = stream_motion(result.robot_motion, "virtual", mjcf=rob.mjcf, accept_degraded=True)
        report.save(out / "stream.json")
        extra = {
            "stream": report.stopped_reason,
            "stream cycles": report.cycles,
            "stream rate (Hz)": round(report.achieved_rate_hz, 2),
            "stream jitter p99 (ms)": round(report.period_jitter_p99_ms, 3),
            "stream max tracking error (rad)": round(report.max_tracking_error_rad, 4),
            "goals out of limits": report.goals_out_of_limits,
            "goals clamped": report.goals_clamped,
        }
    else:
        print("[2/2] not streaming: the plan is unsafe (see report.html)")
    extra["demo time (s)"] = round(time.perf_counter() - t0, 1)
    print_table(result.summary(), None, extra)
    files = sorted(p.name for p in out.iterdir() if p.is_file() and not p.name.startswith("."))
    print(f"output folder: {out.resolve()}  ({', '.join(files)})")
    print(f"open {out.resolve() / 'report.html'} in a browser")
    if not result.passed:
        print(f"the plan is {result.verdict.upper()}: " + "; ".join((result.fidelity or {}).get("reasons") or []))
    streamed = extra.get("stream") in ("completed", "degraded") and extra.get("goals out of limits") == 0
    return 0 if result.safe and streamed else 1
