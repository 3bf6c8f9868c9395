"""The console summary of a plan: a figure with nothing to measure says why."""

from humotion.pipeline.summary import print_table


def test_a_retarget_figure_not_measured_says_why(capsys):
    summary = {"verdict": "passed", "passed": True, "safe": True, "faithful": True,
               "retarget": {"hand_error_mean_mm": 12.5, "foot_sliding_mean_mm_per_frame": None,
                            "not_measured": {"foot_sliding_mean_mm_per_frame": "no foot held: contact coverage 0.00"}}}
    print_table(summary)
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("retarget foot_sliding"))
    assert "not measured (no foot held: contact coverage 0.00)" in line
    assert "retarget hand_error_mean_mm" in out and "12.5" in out
