"""``report.html``: one page a person opens to judge a plan — the video, the plots, the tables.

Everything it shows sits in the same output folder (video and PNGs are linked by relative
path), so the folder can be zipped and shared.
"""

from __future__ import annotations

import html
from pathlib import Path

from humotion.fileio import write_text

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{margin-bottom:.2em} .verdict{display:inline-block;padding:.25em .8em;border-radius:1em;color:#fff;font-weight:600}
.pass{background:#2a8a3e} .fail{background:#b3261e} .unfaithful{background:#b36b00} .warn{color:#b3261e;font-weight:600} table{border-collapse:collapse;margin:1em 0}
td,th{border:1px solid #ccc;padding:.3em .7em;text-align:left} th{background:#f3f3f3}
figure{display:inline-block;margin:.5em} figure img{max-width:520px;border:1px solid #ddd}
video{max-width:100%;border:1px solid #ddd} code{background:#f5f5f5;padding:0 .2em}
"""


def _table(rows, header=None) -> str:
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in header) + "</tr>")
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in row) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "; ".join(_fmt(x) for x in v) or "-"
    return "-" if v is None else str(v)


def write_report(out_dir, summary: dict, *, video: str | None = None, plots: list[str] = (), title: str = "humotion plan") -> Path:
    """Write ``out_dir/report.html``.

    Args:
        out_dir: the plan's output folder.
        summary: the plan summary (``Plan.summary()``).
        video: file name of the MP4 in ``out_dir``, if rendered.
        plots: file names of PNGs in ``out_dir``.
    """
    from humotion.pipeline.summary import headline

    out_dir = Path(out_dir)
    verdict = str(summary.get("verdict") or ("passed" if summary.get("passed") else "unsafe"))
    css = {"passed": "pass", "unfaithful": "unfaithful"}.get(verdict, "fail")
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"]
    parts.append(f"<h1>{html.escape(title)}</h1>")
    parts.append(f"<p><span class='verdict {css}' id='verdict'>{html.escape(verdict.upper())}</span> "
                 f"robot <code>{html.escape(str(summary.get('robot')))}</code>, {summary.get('duration_s')} s, "
                 f"{summary.get('frames')} frames at {summary.get('fps')} fps, action {html.escape(str(summary.get('action') or '-'))}</p>")
    rows = headline(summary)[1:]
    parts.append("<ul id='headline'>" + "".join(
        f"<li{' class=warn' if label.isupper() else ''}><b>{html.escape(label)}</b>: {html.escape(text)}</li>"
        for label, text in rows) + "</ul>")
    fid = summary.get("fidelity") or {}
    reasons = list(summary.get("reasons") or []) + list(fid.get("reasons") or [])
    if reasons:
        parts.append("<h2>Why it did not pass</h2><ul id='reasons'>" + "".join(f"<li>{html.escape(str(r))}</li>" for r in reasons) + "</ul>")
    if fid.get("notes"):
        parts.append("<h2>Keys out of reach</h2><p>Out of the robot's reach or limits, judged against the nearest "
                     "reachable pose (how far it is from the key):</p><ul>"
                     + "".join(f"<li>{html.escape(str(n))}</li>" for n in fid["notes"]) + "</ul>")
    if video:
        parts.append(f"<h2>Motion</h2><video id='video' src='{html.escape(video)}' controls loop muted autoplay></video>")
    if fid.get("keys"):
        th = fid.get("thresholds") or {}
        parts.append("<h2>Fidelity to the keys</h2>")
        parts.append(f"<p>limits: limb direction {th.get('limb_direction_deg')} deg, hand {_fmt(1000 * th.get('hand_error_m', 0))} mm, "
                     f"last frame {th.get('final_joint_rad')} rad from the last key's pose, stretch {th.get('max_stretch')}x</p>")
        parts.append(_table([(k["index"], k["time_s"], k["robot_time_s"],
                              "; ".join(f"{n} {v}" for n, v in k["direction_deg"].items()),
                              "; ".join(f"{n} {_fmt(1000 * v)}" for n, v in k["position_m"].items()),
                              k["failures"] or "met") for k in fid["keys"]],
                            header=("key", "asked at (s)", "played at (s)", "limb direction error (deg)",
                                    "joint position error (mm)", "verdict")))
        tr = fid.get("tracking") or {}
        parts.append(_table([
            ("between keys: limb direction error, mean / max (deg)", f"{_fmt(tr.get('direction_deg_mean'))} / {_fmt(tr.get('direction_deg_max'))}"),
            ("between keys: hand error, mean / max (m)", f"{_fmt(tr.get('hand_error_m_mean'))} / {_fmt(tr.get('hand_error_m_max'))}"),
            ("last frame vs the last key's pose (rad)", f"{_fmt(fid.get('final_joint_error_rad'))} ({fid.get('final_joint')})"),
            ("time stretch (played / asked)", fid.get("stretch")),
        ]))
    details = (summary.get("validation_details") or {})
    parts.append("<h2>Physics check</h2>")
    parts.append(_table([
        ("CoM margin, min (m; must stay >= " + _fmt(details.get("com_margin_required_m")) + ")", summary.get("min_margin_m")),
        ("ZMP margin, min (m; may dip to " + _fmt(details.get("zmp_margin_allowed_m")) + " for up to "
         + _fmt(details.get("zmp_outside_max_s")) + " s)", summary.get("min_zmp_margin_m")),
        ("torque use, max (share of limit)", summary.get("max_torque_ratio")),
        ("fell at (s)", summary.get("fell_at_s")),
    ]))
    if plots:
        parts.append("<div>" + "".join(f"<figure><img src='{html.escape(p)}' alt='{html.escape(p)}'><figcaption>{html.escape(Path(p).stem.replace('_', ' '))}</figcaption></figure>" for p in plots) + "</div>")
    rt = summary.get("retarget") or {}
    if rt:
        parts.append("<h2>Retargeting quality</h2>")
        parts.append(_table([(k, v) for k, v in rt.items() if not isinstance(v, (dict, list))], header=("metric", "value")))
    cands = summary.get("candidates") or []
    if cands:
        keys = list(cands[0].keys())
        parts.append("<h2>Candidates</h2>")
        parts.append(_table([[c.get(k) for k in keys] for c in cands], header=keys))
    meta = summary.get("meta") or {}
    if meta:
        parts.append("<h2>Provenance</h2>")
        parts.append(_table([(k, v) for k, v in meta.items() if not isinstance(v, dict)], header=("field", "value")))
    parts.append("</body></html>")
    return write_text(out_dir / "report.html", "\n".join(parts))
