"""Every ``humotion ...`` command of README.md's fenced blocks and of every subcommand's
``--help`` "examples:" runs, as written.

The commands run in order, each in a fresh interpreter, in one scratch folder laid out like a
checkout's root: ``humotion/`` (the package, for paths like ``humotion/assets/keyframes/bow.yaml``)
and ``../shared`` (where present) are links. The README's own commands make the files later ones
read (``wave-plan/plan.npz``, ``out/walk/robot_motion.npz``, ``my_robot.yaml``); the placeholder
inputs the docs name (``walk.bvh``, ``clip.bvh``, ``partial.npz``, ``my_robot.xml``, ...) are made
here, each from a bundled or shared file (:data:`PLACEHOLDERS`).

Commands that need ``../shared`` skip with that reason where it is absent; those that need a
servo on a serial port skip; the few too slow for a test run (training, the full evaluation,
whole-dataset batches) are listed in :data:`SLOW` with their cost and run only with
``HUMOTION_SLOW_EXAMPLES=1``.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from humotion.motion.datasets import shared_root

ROOT = Path(__file__).resolve().parents[1]

SLOW = {
    "humotion train": "trains the CVAE: ~75 min on this CPU",
    "humotion evaluate": "the full evaluation on the test split: minutes on this CPU",
    "../shared/data/cmu/test --recursive": "retargets (and checks) a whole dataset folder: many minutes",
}
NEEDS_SERIAL = "--port /dev/tty"
# Exit codes a command may end with besides 0, and why each is not a failure of the example.
ALSO_OK = {
    "humotion plan": ({1}, "1: the plan was written but is unsafe or unfaithful (a verdict, not an error)"),
    "humotion check": ({1}, "1: the motion failed the check (a verdict, not an error)"),
    "--verify": ({1}, "1: the proposed config failed a sanity check (a verdict, with what to change)"),
    "--virtual": ({4}, "4: a loaded machine streamed below 95 % of the rate (reported degraded)"),
    "humotion demo": ({1, 4}, "as plan and stream"),
}
STDIN = "\n\nq\n"  # record-keys: two poses, then finish


def readme_commands() -> list[str]:
    """The ``humotion ...`` commands of README.md's fenced code blocks (comments cut)."""
    text = (ROOT / "README.md").read_text()
    out = []
    for block in re.findall(r"^```[^\n]*\n(.*?)^```", text, re.S | re.M):
        for line in block.splitlines():
            for part in line.split("&&"):
                command = _strip_comment(part)
                if command.startswith("humotion "):
                    out.append(command)
    return out


def help_commands() -> list[str]:
    """The ``humotion ...`` lines of every subcommand's --help after "examples:" / "example:"."""
    from humotion.pipeline.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for command in sub.choices.values():
        listing = False
        for line in command.format_help().splitlines():
            text = line.strip()
            if text.startswith("example: "):
                out.append(_strip_comment(text[len("example: "):]))
            elif text == "examples:":
                listing = True
            elif listing and not text:
                listing = False
            elif listing and text.startswith("humotion "):
                out.append(_strip_comment(text))
    return out


def _strip_comment(text: str) -> str:
    return re.sub(r"\s+#.*$", "", text).strip()


def _unique(commands: list[str]) -> list[str]:
    return list(dict.fromkeys(commands))


COMMANDS = _unique(readme_commands() + help_commands())


def _shared_file(rel: str):
    def make(ws: Path, target: Path) -> None:
        root = shared_root()
        if root is None:
            pytest.skip("../shared is absent: this example reads a real mocap file")
        shutil.copy(root / rel, target)
    return make


def _humo20_mjcf(ws: Path, target: Path) -> None:
    from humotion.retarget.robots import robot_config_path

    shutil.copy(robot_config_path("humo20").parent / "humo20.xml", target)


def _partial(ws: Path, target: Path) -> None:
    from humotion.motion.io import save_motion
    from humotion.pipeline.bundled import resolve_keyframes
    from humotion.pipeline.keyframes import load_keyframes

    save_motion(load_keyframes(resolve_keyframes("bow")).to_partial_motion(), target)


def _copy_of(produced: str):
    def make(ws: Path, target: Path) -> None:
        if not (ws / produced).exists():
            pytest.fail(f"{produced}, made by an earlier example, is missing")
        shutil.copy(ws / produced, target)
    return make


PLACEHOLDERS = {
    "walk.bvh": _shared_file("data/bandai-namco-2/data/dataset-2_walk_normal_001.bvh"),
    "clip.bvh": _shared_file("data/bandai-namco-1/data/dataset-1_bow_happy_001.bvh"),
    "partial.npz": _partial,
    "my_robot.xml": _humo20_mjcf,
    "robot.xml": _humo20_mjcf,
    "plan.npz": _copy_of("wave-plan/plan.npz"),
}


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A scratch folder laid out like a checkout's root (see the module doc)."""
    top = tmp_path_factory.mktemp("examples")
    ws = top / "checkout"
    ws.mkdir()
    (ws / "humotion").symlink_to(ROOT / "humotion", target_is_directory=True)
    if shared_root() is not None:
        (top / "shared").symlink_to(shared_root(), target_is_directory=True)
    return ws


def test_the_docs_have_examples():
    assert len(readme_commands()) >= 20 and len(help_commands()) >= 20
    assert "humotion info" in COMMANDS  # the README points to it for the action labels


@pytest.mark.parametrize("command", COMMANDS)
def test_example_runs(command, workspace):
    for marker, reason in SLOW.items():
        if marker in command and not os.environ.get("HUMOTION_SLOW_EXAMPLES"):
            pytest.skip(f"too slow for a test run ({reason}); HUMOTION_SLOW_EXAMPLES=1 runs it")
    if NEEDS_SERIAL in command:
        pytest.skip("needs servos on a serial port")
    if "../shared" in command and shared_root() is None:
        pytest.skip("../shared is absent: this example reads real mocap")
    if "--engine ray" in command:
        pytest.importorskip("ray", reason="the Ray engine needs `pip install -e '.[ray]'`")
    argv = shlex.split(command)
    for arg in argv[1:]:
        if arg in PLACEHOLDERS and not (workspace / arg).exists():
            PLACEHOLDERS[arg](workspace, workspace / arg)
    env = dict(os.environ, MUJOCO_GL="egl")
    result = subprocess.run([sys.executable, "-m", "humotion.pipeline.cli", *argv[1:]], cwd=workspace, env=env,
                            input=STDIN, capture_output=True, text=True, timeout=1800)
    allowed = {0}
    for marker, (codes, _why) in ALSO_OK.items():
        if marker in command:
            allowed |= codes
    assert result.returncode in allowed, f"{command}: exit {result.returncode}\n{result.stderr[-3000:]}"
    assert "Traceback" not in result.stderr, result.stderr[-3000:]
