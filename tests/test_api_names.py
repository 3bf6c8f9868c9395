"""Every name in ``humotion.__all__`` works on a fresh import; docs/api.md is up to date."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

import humotion

ROOT = Path(__file__).resolve().parents[1]


def _fresh(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)


@pytest.mark.parametrize("name", humotion.__all__)
def test_each_name_works_on_a_fresh_import(name):
    result = _fresh(f"import humotion; obj = humotion.{name}; assert callable(obj), type(obj)")
    assert result.returncode == 0, result.stderr


def test_star_import_gives_every_name():
    result = _fresh("from humotion import *\nimport humotion\nnames = dir()\n"
                    "missing = [n for n in humotion.__all__ if n not in names]\nassert not missing, missing")
    assert result.returncode == 0, result.stderr


def test_retarget_is_the_function_and_the_package_on_a_fresh_import():
    result = _fresh(
        "import humotion\n"
        "from humotion.retarget.retarget import stand_motion\n"
        "result = humotion.retarget(stand_motion(5, 25.0), 'humo20')\n"
        "assert result.motion.qpos.shape == (5, 27)\n"
        "import humotion.retarget.robots\n"
        "assert humotion.retarget.robots.load_robot('humo20').name == 'humo20'\n"
        "assert humotion.retarget(stand_motion(3, 25.0), 'humo20').motion.num_frames == 3\n")
    assert result.returncode == 0, result.stderr


def test_import_humotion_loads_neither_torch_nor_mujoco():
    result = _fresh("import sys, humotion; heavy = {'torch', 'mujoco'} & set(sys.modules); assert not heavy, heavy")
    assert result.returncode == 0, result.stderr


def test_api_page_is_up_to_date():
    spec = importlib.util.spec_from_file_location("gen_api", ROOT / "docs" / "gen_api.py")
    gen_api = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen_api)
    assert gen_api.PAGE.read_text() == gen_api.render(), "docs/api.md is out of date: run python docs/gen_api.py"


def test_api_page_documents_every_name():
    page = (ROOT / "docs" / "api.md").read_text()
    for name in humotion.__all__:
        assert f"\n## humotion.{name} (" in page, name
