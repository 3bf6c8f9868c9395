import json

import numpy as np

from humotion.model.evaluate import evaluate, fid, format_table, inception_score, last_pose_hold, linear_interpolation, mpjpe_mm
from humotion.pipeline.cli import main


def test_fid_is_zero_for_identical_sets_and_grows_with_shift():
    a = np.random.default_rng(0).standard_normal((200, 4))
    assert abs(fid(a, a)) < 1e-6
    assert fid(a, a + 1.0) > fid(a, a + 0.5) > 3.9 * 0.25


def test_inception_score_bounds():
    A = 5
    assert abs(inception_score(np.full((10, A), 1 / A)) - 1.0) < 1e-9
    assert abs(inception_score(np.eye(A)) - A) < 1e-6


def test_linear_interpolation_is_exact_on_linear_motion():
    T = 64
    pos = np.zeros((T, 2, 3), np.float32)
    pos[:, :, 0] = np.arange(T)[:, None] * 0.1
    mask = np.ones((T, 2), bool)
    mask[17:47] = False
    out = linear_interpolation(np.where(mask[..., None], pos, 0), mask)
    assert np.abs(out - pos).max() < 1e-5
    assert mpjpe_mm(out[None], pos, (~mask).astype(float))[0] < 0.01


def test_last_pose_hold():
    pos = np.random.default_rng(0).standard_normal((2, 20, 3, 3))
    out = last_pose_hold(pos, 10)
    assert np.array_equal(out[:, :10], pos[:, :10]) and np.array_equal(out[:, 15], pos[:, 9])


def test_evaluate_end_to_end_and_cli(tiny_models, tmp_path):
    res = evaluate(tiny_models["cvae"], tiny_models["noaction"], tiny_models["classifier_eval"],
                   max_windows=6, samples=3, progress=False)
    assert res["windows"] == 6
    c, g = res["completion"], res["generation"]
    assert c["linear_interpolation"] > 0 and c["model"]["mpjpe_best"] <= c["model"]["mpjpe_single"]
    for key in ("model", "noaction", "last_pose_hold"):
        assert 0.0 <= g[key]["accuracy"] <= 1.0 and np.isfinite(g[key]["fid_g"]) and g[key]["is"] >= 1.0 - 1e-9
    assert g["model"]["diversity"] > 0 and g["last_pose_hold"]["diversity"] == 0
    assert "| linear interpolation |" in format_table(res)
    out = tmp_path / "eval.json"
    code = main(["evaluate", "--checkpoint", str(tiny_models["cvae"]), "--noaction", str(tiny_models["noaction"]),
                 "--classifier", str(tiny_models["classifier_eval"]), "--max-windows", "3", "--samples", "2",
                 "--json", str(out)])
    assert code == 0 and json.loads(out.read_text())["windows"] == 3
