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
    st = res["splits"]["test"]
    assert sum(v["windows"] for v in st["model"]["per_class"].values()) == 6
    assert 0 <= st["model"]["floor_penetration"] <= 1 and st["model"]["bone_deviation"] >= 0
    # Synthesized bones are laid at the given frames' lengths (kinematics.set_bone_lengths): even
    # a tiny, barely trained model's are within 1 % of the clips' (the real frames' own spread).
    assert st["model"]["bone_deviation"] < 0.01 and st["real_kinematics"]["bone_deviation"] < 0.01
    sw = g["model"]["swapped"]
    assert 0 <= sw["accuracy_within_dataset"] <= 1 and np.isfinite(sw["fid_g"])
    assert g["model"]["apd"]["model"] > 0 and g["model"]["diversity_norm"] > 0
    tr = g["model"]["pelvis_travel"]
    assert sum(v["windows"] for v in tr["per_class"].values()) == 6
    assert all(v["model_m"] >= 0 and v["real_m"] >= 0 for v in tr["per_class"].values())
    if tr["in_place_windows"]:
        assert 0 <= tr["share_beyond"] <= 1 and "Pelvis travel from 1 given frame" in format_table(res)
    else:
        assert tr["model_m"] is None and "not measured" in format_table(res)
    out = tmp_path / "eval.json"
    code = main(["evaluate", "--checkpoint", str(tiny_models["cvae"]), "--noaction", str(tiny_models["noaction"]),
                 "--classifier", str(tiny_models["classifier_eval"]), "--max-windows", "3", "--samples", "2",
                 "--smoothing", "0", "--json", str(out)])
    rough = json.loads(out.read_text())
    assert code == 0 and rough["windows"] == 3 and rough["smoothing_s"] == 0 and res["smoothing_s"] > 0
    assert "smoothing 0 s" in format_table(rough)


def test_pairwise_distance_and_the_class_floor_of_fid_a():
    from humotion.model.evaluate import fid_per_class, pairwise_distance_mm

    d = np.zeros((3, 4, 2, 3))
    d[1, :, :, 0] = 0.01
    w = np.ones((4, 2))
    assert abs(pairwise_distance_mm(d, w) - 1000 * 0.01 * 4 / 6) < 1e-6  # 4 of the 6 ordered pairs 10 mm apart
    f = np.random.default_rng(0).standard_normal((40, 3))
    y = np.array([0] * 29 + [1] * 11)
    assert np.isnan(fid_per_class(f, y, f, y))  # no class has 30 windows
    assert np.isfinite(fid_per_class(f, np.zeros(40, int), f, np.zeros(40, int)))


def test_swapped_labels_stay_within_the_dataset():
    from humotion.model.evaluate import _swap_labels

    labels = np.array([0, 1, 2, 3, 4, 5])
    sets = np.array([0, 0, 0, 1, 1, 2])
    out = _swap_labels(labels, sets, 0)
    assert set(out[:3]) <= {0, 1, 2} and set(out[3:5]) <= {3, 4} and out[5] == 5
    assert (out[:5] != labels[:5]).all()
    from humotion.model.evaluate import _label_mix

    mix = _label_mix(labels, sets, out, 0)  # real windows of the requested labels, same dataset
    assert (labels[mix] == out).all() and (sets[mix] == sets).all()


def test_pelvis_travel_is_the_farthest_horizontal_distance_from_the_start():
    from humotion.model.evaluate import pelvis_travel

    pos = np.zeros((2, 5, 21, 3))
    pos[0, :, 0, 0] = [0.0, 0.3, 0.1, 0.0, 0.0]  # out 0.3 m and back
    pos[0, :, 0, 2] = [0.0, 5.0, 0.0, 0.0, 0.0]  # height is not travel
    pos[1, :, 0, :2] = [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.3, 0.4]
    assert np.allclose(pelvis_travel(pos), [0.3, 0.5])


def test_matched_style_ratio_compares_the_same_classes_of_the_same_dataset():
    """Standard windows of another dataset, or of classes the style split lacks, do not enter;
    each class counts as often as in the style split."""
    from humotion.model.evaluate import matched_style_ratio

    style_best = np.array([20.0, 20.0, 20.0, 100.0])
    style_labels = np.array([0, 0, 0, 1])
    std_best = np.array([10.0, 50.0, 5.0, 1000.0, 8.0])
    std_labels = np.array([0, 1, 2, 0, 3])
    std_sets = np.array([1, 1, 1, 0, 1])
    r = matched_style_ratio(style_best, style_labels, std_best, std_labels, std_sets, style_set=1)
    assert np.isclose(r["ratio"], (3 * 20 + 100) / (3 * 10 + 50)) and r["left_out"] == []
    r = matched_style_ratio(style_best, np.array([0, 0, 0, 4]), std_best, std_labels, std_sets, style_set=1)
    assert np.isclose(r["ratio"], 2.0) and r["left_out"] == [4]
    r = matched_style_ratio(style_best, style_labels, std_best, std_labels, std_sets, style_set=7)
    assert r["ratio"] is None and "no class" in r["why"]


def test_generation_metrics_per_dataset_only_where_both_sides_have_enough_windows(tiny_models):
    from humotion.model.evaluate import MIN_CLASS_WINDOWS, EvalClassifier, _generation_metrics

    cl = EvalClassifier(tiny_models["classifier_eval"])
    rng = np.random.default_rng(0)
    N, S, T, J = 2 * MIN_CLASS_WINDOWS + 5, 2, 64, 21
    gen = rng.normal(0, 0.3, (N, S, T, J, 3)).astype(np.float32)
    known = np.ones((N, T, J), bool)
    sets = np.array([0] * MIN_CLASS_WINDOWS + [2] * MIN_CLASS_WINDOWS + [1] * 5)  # too few of set 1
    ref_f, _ = cl(rng.normal(0, 0.3, (3 * MIN_CLASS_WINDOWS, T, J, 3)).astype(np.float32), np.ones((3 * MIN_CLASS_WINDOWS, T, J), bool))
    ref_sets = np.repeat([0, 1, 2], MIN_CLASS_WINDOWS)
    labels = np.zeros(N, np.int64)
    ref_y = np.zeros(len(ref_f), np.int64)
    m = _generation_metrics(cl, gen, known, labels, ref_f, ref_y, 1.0, sets, ref_sets)
    assert set(m["per_dataset"]) == {"cmu", "bandai2"}
    assert all(np.isfinite(v["fid_g"]) and v["windows"] == MIN_CLASS_WINDOWS for v in m["per_dataset"].values())
    assert "per_dataset" not in _generation_metrics(cl, gen, known, labels, ref_f, ref_y, 1.0)
