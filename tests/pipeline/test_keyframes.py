import subprocess
import sys

import numpy as np
import pytest

from humotion.errors import InputError
from humotion.motion.canonical import CANONICAL_JOINTS
from humotion.pipeline.keyframes import load_keyframes

GOOD = """duration: 4
action: wave-right-hand
keys:
  - {time: 0, pose: stand}
  - {time: 1.2, pose: wave-up}
  - {time: 1.8, pose: wave-down}
  - time: 2.4
    joints: {r_wrist: [0.1, -0.5, 1.8]}
  - {time: 4, pose: stand}
"""


def _write(tmp_path, text):
    p = tmp_path / "keys.yaml"
    p.write_text(text)
    return p


def test_good_file_to_partial_motion(tmp_path):
    k = load_keyframes(_write(tmp_path, GOOD))
    m = k.to_partial_motion()
    assert m.num_frames == 101 and m.fps == 25 and m.action == "wave-right-hand"
    assert list(np.flatnonzero(m.mask.any(axis=1))) == [0, 30, 45, 60, 100]
    assert m.mask[60].sum() == 1 and m.mask[60, CANONICAL_JOINTS.index("r_wrist")]
    np.testing.assert_allclose(m.positions[60, CANONICAL_JOINTS.index("r_wrist")], [0.1, -0.5, 1.8])


@pytest.mark.parametrize(
    "edit, line, field, words",
    [
        (("wave-down", "wave-dwn"), 6, "keys[2].pose", "unknown pose"),
        (("r_wrist:", "r_wristt:"), 8, "keys[3].joints.r_wristt", "unknown joint"),
        (("time: 1.8", "time: 1.0"), 6, "keys[2].time", "must increase"),
        (("time: 4,", "time: 5,"), 9, "keys[4].time", "beyond the duration"),
        (("1.8]}", ".nan]}"), 8, "keys[3].joints.r_wrist", "NaN"),
        (("1.8]}", "3.8]}"), 7, "keys[3].joints.r_wrist", "out of human reach"),
        (("duration: 4", "duration: -1"), 1, "duration", "positive"),
        (("action:", "acton:"), 2, "acton", "unknown field"),
    ],
)
def test_errors_name_line_and_field(tmp_path, edit, line, field, words):
    with pytest.raises(InputError) as e:
        load_keyframes(_write(tmp_path, GOOD.replace(*edit)))
    assert e.value.line == line and e.value.field == field and words in str(e.value), str(e.value)


def test_from_file_key(tmp_path, shared_data):
    bvh = shared_data / "bandai-namco-1/data/dataset-1_bow_normal_001.bvh"
    text = f"duration: 2\nkeys:\n  - {{time: 0, pose: stand}}\n  - time: 1\n    from_file: {{path: {bvh}, frame: 40}}\n"
    m = load_keyframes(_write(tmp_path, text)).to_partial_motion()
    assert m.mask[25].sum() == 19  # Bandai has no hand points
    assert abs(m.positions[25, 0, 0]) < 1e-6 and abs(m.positions[25, 0, 1]) < 1e-6  # pelvis over the origin


def test_cli_exit_code_2(tmp_path):
    p = _write(tmp_path, GOOD.replace("wave-down", "wave-dwn"))
    r = subprocess.run([sys.executable, "-m", "humotion.pipeline.cli", "plan", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "keys.yaml:6" in r.stderr


def test_bundled_gestures_plan_without_repair():
    """Every bundled keyframe file gives model candidates that pass as planned: safe in physics
    and faithful to every key, without repair, at most a little slower than asked."""
    import warnings

    from humotion.pipeline.bundled import KEYFRAMES_DIR
    from humotion.pipeline.planner import plan
    from humotion.retarget.robots import load_robot

    robot = load_robot("humo20")
    warnings.simplefilter("ignore")
    for path in sorted(KEYFRAMES_DIR.glob("*.yaml")):
        p = plan(path, robot, samples=2, out=None, render=False, progress=False)
        assert p.passed and not p.meta["repaired"] and p.meta["synthesizer"] == "model", path.name
        assert sum(c["verdict"] == "passed" for c in p.candidates) >= 1, path.name
        assert p.fidelity["stretch"] <= 1.25 and p.fidelity["final_joint_error_rad"] <= 0.1, path.name


def test_a_raised_hand_from_the_model_starts_and_ends_in_the_keyed_stand():
    """The bundled raise-hand keys a stand at both ends. Scaled by the synthesized motion's own
    bones (its forearm stretched towards the raised-hand key), humo20's hand targets at those
    stands fell short of its arm and it stood hands on hips, elbow out 1.5 rad, while every
    figure read faithful. Model candidates are scaled by the keys' bones, as the fallback is."""
    import warnings

    from humotion.motion.canonical import CANONICAL
    from humotion.motion.motion import Motion
    from humotion.motion.poses import pose
    from humotion.pipeline.bundled import KEYFRAMES_DIR
    from humotion.pipeline.planner import plan
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.robots import load_robot

    warnings.simplefilter("ignore")
    robot = load_robot("humo20")
    stand = Retargeter(robot)(Motion(np.repeat(pose("stand")[None], 5, 0), 25.0, CANONICAL)).motion.qpos[-1]
    arms = [robot.model.joint(j).qposadr[0] for j in robot.joint_names if "sho" in j or "el" in j]
    p = plan(KEYFRAMES_DIR / "raise-hand.yaml", robot, samples=2, out=None, render=False, progress=False)
    assert p.meta["synthesizer"] == "model"
    q = p.robot_motion.qpos
    for frame in (0, -1):
        assert np.abs(q[frame, arms] - stand[arms]).max() < 0.2, (frame, q[frame, arms], stand[arms])
