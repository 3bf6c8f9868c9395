"""The closing summary table every pipeline command prints: the verdict first, then its two
answers (is it safe? is it the gesture the keys ask for?), then what was changed to get there
(a fallback, a repair, a slower timing), then the figures."""

from __future__ import annotations

from pathlib import Path


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _yes_no(v, unknown: str) -> str:
    return unknown if v is None else ("yes" if v else "NO")


def headline(summary: dict) -> list[tuple[str, str]]:
    """(label, text) rows that lead the console summary and the report: the verdict, both
    answers, and every change made to the motion the keys asked for."""
    fid = summary.get("fidelity") or {}
    rows = [("verdict", str(summary.get("verdict") or ("passed" if summary.get("passed") else "failed")).upper()),
            ("safe (physics check)", _yes_no(summary.get("safe", summary.get("passed")), "not checked")),
            ("faithful (the keys)", _yes_no(fid.get("faithful"), f"not judged: {fid.get('reason') or 'no keys'}"))]
    if summary.get("fallback"):
        rows.append(("FALLBACK", summary["fallback"]))
    if summary.get("repaired"):
        rows.append(("REPAIRED", str((summary.get("meta") or {}).get("repair") or "yes")))
    asked, stretch = summary.get("asked_duration_s"), fid.get("stretch")
    if asked is not None and stretch is not None:
        text = f"{_fmt(summary.get('duration_s'))} s for {_fmt(asked)} s asked ({stretch:.2f}x"
        limit = (fid.get("thresholds") or {}).get("max_stretch")
        text += f", limit {limit:g}x)" if limit is not None else ")"
        retimed = (summary.get("meta") or {}).get("retimed") or {}
        where = [f"{s['from_s']:.2f}-{s['to_s']:.2f} s x{s['factor']:.2f} ({s.get('limit', '?')})"
                 for s in retimed.get("segments") or []]
        if stretch > 1.0 + 1e-6 and where:
            text += "; slowed " + ", ".join(where[:3]) + (" ..." if len(where) > 3 else "")
        rows.append(("timing", text))
    return rows


def print_table(summary: dict, out: Path | None = None, extra: dict | None = None) -> None:
    """A two-column table of a plan summary (and ``extra`` rows), then where the files are."""
    fid = summary.get("fidelity") or {}
    rows = headline(summary) + [
        ("robot", summary.get("robot")),
        ("duration", f"{_fmt(summary.get('duration_s'))} s, {summary.get('frames')} frames at {_fmt(summary.get('fps'))} fps"),
        ("action", summary.get("action")),
        ("candidates", len(summary.get("candidates") or [])),
        ("chosen", summary.get("chosen_candidate")),
        ("worst key limb direction (deg)", fid.get("worst_direction_deg")),
        ("worst key hand error (m)", fid.get("worst_hand_error_m")),
        ("last frame vs last key (rad)", fid.get("final_joint_error_rad")),
        ("min CoM margin (m)", summary.get("min_margin_m")),
        ("min ZMP margin (m)", summary.get("min_zmp_margin_m")),
        ("max torque / limit", summary.get("max_torque_ratio")),
        ("fell at (s)", summary.get("fell_at_s")),
    ]
    rt = summary.get("retarget") or {}
    for key in ("hand_error_mean_mm", "foot_sliding_mean_mm_per_frame", "joint_limit_violations", "frames_per_second"):
        if key in rt:
            value = rt[key]
            if value is None:  # nothing to measure: say why, never a bare "-"
                value = f"not measured ({(rt.get('not_measured') or {}).get(key, 'no value')})"
            rows.append((f"retarget {key}", value))
    rows += list((extra or {}).items())
    width = max(len(str(k)) for k, _ in rows)
    line = "-" * (width + 40)
    print(line)
    for k, v in rows:
        print(f"{str(k):<{width}}  {_fmt(v)}")
    for r in list(summary.get("reasons") or []) + list(fid.get("reasons") or []):
        print(f"{'reason':<{width}}  {r}")
    if fid.get("notes"):
        print(f"{'out of reach':<{width}}  judged against the nearest reachable pose: " + "; ".join(fid["notes"]))
    print(line)
    if out is not None:
        print(f"wrote {out.resolve()}/: plan.npz plan.json report.html")
