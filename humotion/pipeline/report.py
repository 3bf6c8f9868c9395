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
.pass{background:#2a8a3e} .fail{background:#b3261e} table{border-collapse:collapse;margin:1em 0}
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
    out_dir = Path(out_dir)
    passed = bool(summary.get("passed"))
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"]
    parts.append(f"<h1>{html.escape(title)}</h1>")
    parts.append(f"<p><span class='verdict {'pass' if passed else 'fail'}' id='verdict'>{'PASSED' if passed else 'FAILED'}</span> "
                 f"robot <code>{html.escape(str(summary.get('robot')))}</code>, {summary.get('duration_s')} s, "
                 f"{summary.get('frames')} frames at {summary.get('fps')} fps, action {html.escape(str(summary.get('action') or '-'))}"
                 f"{' (repaired)' if summary.get('repaired') else ''}</p>")
    if summary.get("reasons"):
        parts.append("<h2>Why it failed</h2><ul>" + "".join(f"<li>{html.escape(str(r))}</li>" for r in summary["reasons"]) + "</ul>")
    if video:
        parts.append(f"<h2>Motion</h2><video id='video' src='{html.escape(video)}' controls loop muted autoplay></video>")
    parts.append("<h2>Physics check</h2>")
    parts.append(_table([
        ("stability margin, min (m)", summary.get("min_margin_m")),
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
