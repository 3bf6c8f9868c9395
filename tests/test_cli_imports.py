"""``humotion --help`` (and building the parser) loads neither torch nor mujoco nor mink.

Not timed (timings are in benchmarks/cli_startup.py): what is checked is which modules a fresh
interpreter holds after the command, which is what makes it fast.
"""

import subprocess
import sys

import pytest

HEAVY = ("torch", "mujoco", "mink", "matplotlib", "scipy")


def _modules_after(argv: list[str]) -> list[str]:
    code = ("import sys\nfrom humotion.pipeline.cli import main\n"
            f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
            f"print('HEAVY:' + ','.join(sorted(set({HEAVY!r}) & set(sys.modules))))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    last = result.stdout.strip().splitlines()[-1]
    assert last.startswith("HEAVY:"), result.stdout
    return [m for m in last[len("HEAVY:"):].split(",") if m]


def test_help_imports_no_heavy_module():
    assert _modules_after(["--help"]) == []


@pytest.mark.parametrize("command", ["plan", "retarget", "check", "play", "stream", "export", "inspect", "sample",
                                     "evaluate", "info"])
def test_a_command_help_imports_no_heavy_module(command):
    assert _modules_after([command, "--help"]) == []


def test_the_stage_packages_are_light_on_import():
    code = ("import sys, humotion.model, humotion.retarget, humotion.sim, humotion.motion, humotion.hardware\n"
            f"heavy = sorted(set({HEAVY!r}) & set(sys.modules)); assert not heavy, heavy")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_lazy_names_still_resolve():
    from humotion.model import load_model
    from humotion.retarget import load_robot, retarget
    from humotion.sim import build_sim_robot, simulate

    import humotion.retarget.retarget as submodule_import  # binds the package's name `retarget` again

    import humotion.retarget

    assert callable(load_model) and callable(load_robot) and callable(simulate) and callable(build_sim_robot)
    assert humotion.retarget.retarget is retarget and callable(retarget) and submodule_import is retarget
