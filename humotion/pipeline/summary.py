"""The closing summary table every pipeline command prints."""

from __future__ import annotations

from pathlib import Path


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def print_table(summary: dict, out: Path | None = None, extra: dict | None = None) -> None:
    """A two-column table of a plan summary (and ``extra`` rows), then where the files are."""
    rows = [
        ("verdict", "PASSED" if summary.get("passed") else "FAILED"),
        ("robot", summary.get("robot")),
        ("duration", f"{_fmt(summary.get('duration_s'))} s, {summary.get('frames')} frames at {_fmt(summary.get('fps'))} fps"),
        ("action", summary.get("action")),
        ("candidates", len(summary.get("candidates") or [])),
        ("chosen", summary.get("chosen_candidate")),
        ("repaired", summary.get("repaired")),
        ("min stability margin (m)", summary.get("min_margin_m")),
        ("max torque / limit", summary.get("max_torque_ratio")),
        ("fell at (s)", summary.get("fell_at_s")),
    ]
    rt = summary.get("retarget") or {}
    for key in ("hand_error_mean_mm", "foot_sliding_mean_mm_per_frame", "joint_limit_violations", "frames_per_second"):
        if key in rt:
            rows.append((f"retarget {key}", rt[key]))
    rows += list((extra or {}).items())
    width = max(len(str(k)) for k, _ in rows)
    line = "-" * (width + 40)
    print(line)
    for k, v in rows:
        print(f"{str(k):<{width}}  {_fmt(v)}")
    for r in summary.get("reasons") or []:
        print(f"{'reason':<{width}}  {r}")
    print(line)
    if out is not None:
        print(f"wrote {out.resolve()}/: plan.npz plan.json report.html")
