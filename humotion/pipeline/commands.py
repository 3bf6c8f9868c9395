"""Pipeline commands: ``humotion demo`` (and, as the stages land, ``plan``)."""

from __future__ import annotations

import argparse


def register(sub) -> None:
    p = sub.add_parser(
        "demo",
        help="run the whole pipeline on bundled files only",
        description="Bundled keyframes -> plan -> report -> a stream over the virtual servo bus, "
        "using only files that ship with humotion, writing only into one output folder.\n\n"
        "example: humotion demo --out humotion-demo",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", default="humotion-demo", help="output folder (created)")
    p.set_defaults(func=run_demo)


def run_demo(args) -> int:
    from humotion.pipeline.demo import demo

    return demo(args.out)
