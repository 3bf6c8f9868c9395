"""Regenerate docs/report.png (the README's picture of report.html) from the current demo.

    python docs/make_report_png.py [--out docs/report.png] [--keep DIR]

Runs ``humotion demo`` into a temporary folder (or ``--keep DIR``), then takes a screenshot of
its ``report.html`` with Debian's headless ``chromium`` (``apt-get install -y chromium``),
giving the page's video time to load its first frame. Without ``chromium`` it says so and exits
1, writing nothing; ``--out`` is replaced only by a complete screenshot.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

WINDOW = (825, 1125)  # pixels: the page's column and the plots, as the README shows them
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--mute-audio",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
         "--autoplay-policy=no-user-gesture-required", "--virtual-time-budget=15000"]


def run_demo(folder: Path) -> Path:
    """``humotion demo --out FOLDER/demo``; the report.html it wrote."""
    demo = folder / "demo"
    r = subprocess.run([sys.executable, "-m", "humotion.pipeline.cli", "demo", "--out", str(demo)], check=False, timeout=3600)
    report = demo / "report.html"
    if not report.exists():
        sys.exit(f"humotion demo exited {r.returncode} without writing {report}")
    if r.returncode:
        print(f"note: humotion demo exited {r.returncode} (the plan's verdict); the report shows it")
    return report


def screenshot(report: Path, out: Path, profile: Path) -> None:
    """PNG of ``report`` at :data:`WINDOW`, written to ``out`` only when complete."""
    tmp = out.with_name(f".{out.stem}.tmp{os.getpid()}.png")
    try:
        subprocess.run(["chromium", *FLAGS, f"--user-data-dir={profile}", f"--screenshot={tmp}",
                        f"--window-size={WINDOW[0]},{WINDOW[1]}", report.resolve().as_uri()],
                       capture_output=True, check=False, timeout=300)
        if not tmp.exists() or tmp.stat().st_size == 0:
            sys.exit("chromium wrote no screenshot")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "report.png")
    ap.add_argument("--keep", type=Path, help="run the demo in this folder and keep it (default: a temp folder)")
    args = ap.parse_args()
    if shutil.which("chromium") is None:
        print("chromium is not installed (Debian: apt-get install -y chromium); docs/report.png not regenerated",
              file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        screenshot(run_demo(folder), args.out, Path(tmp) / "profile")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
