"""`robot-config --verify`: the bundled motions retargeted and checked; a sanity table; exit 1
with what to change where a config is wrong."""

import numpy as np
import yaml
from test_frames import humanoid_xml

from humotion.pipeline.cli import main
from humotion.retarget.propose import propose_config
from humotion.retarget.robots import load_robot, robot_config_path
from humotion.retarget.verify import (
    CLIPS,
    SOLE_AREA_MIN_M2,
    VERIFY_DIR,
    format_table,
    load_verify_clips,
    sole_areas,
    standing_up,
    verdict,
    verify_robot,
)


def _rows(out: str) -> dict[str, list[str]]:
    return {cells[0]: cells for cells in ([c.strip() for c in line.strip("|").split("|")]
                                          for line in out.splitlines() if line.startswith("| ")) if cells[0] in CLIPS}


def test_bundled_clips_need_no_shared_folder():
    clips = load_verify_clips()
    assert [c.action for c in clips] == list(CLIPS)
    assert all(c.num_frames >= 60 and VERIFY_DIR in (VERIFY_DIR / f"{n}.npz").parents for c, n in zip(clips, CLIPS))
    up = clips[CLIPS.index("arms-up")]
    wrist = up.joint("l_wrist")[:, 2] - up.joint("l_shoulder")[:, 2]
    reach = np.linalg.norm(up.joint("l_wrist") - up.joint("l_shoulder"), axis=1)
    assert wrist[-1] > 0.4 and reach.min() > 0.9 * reach.max()  # raised, never folded through the shoulder


def test_bundled_humo20_verifies_and_exits_0(capsys):
    cfg = robot_config_path("humo20")
    assert main(["robot-config", str(cfg.parent / "humo20.xml"), "--config", str(cfg), "--verify"]) == 0
    out = capsys.readouterr().out
    rows = _rows(out)
    assert list(rows) == list(CLIPS) and all(r[-1] == "yes" for r in rows.values())
    assert rows["stand"][6] == "20/20" and "verify: 5 of 5 clips pass" in out


def test_motor_driven_y_up_test_robot_gets_servos_and_a_table(tmp_path, capsys):
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml("yup", splay=0.3, motors=True))
    out_cfg = tmp_path / "bot.yaml"
    code = main(["robot-config", str(xml), "--out", str(out_cfg), "--verify"])
    out = capsys.readouterr().out
    rows = _rows(out)
    assert list(rows) == list(CLIPS)
    assert all(r[6] == "18/18" for r in rows.values())  # every motor joint's torque compared
    for clip in ("stand", "t-pose", "arms-up"):
        assert rows[clip][-1] == "yes", out
    assert code == (0 if all(r[-1] == "yes" for r in rows.values()) else 1)
    raw = yaml.safe_load(out_cfg.read_text())
    assert raw["actuators"]["joints"]["lknee"]["force"] == 50  # ctrlrange 1 x gear 50


def test_a_robot_turned_on_its_side_fails_upright_and_names_frame(tmp_path):
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml("zup"))
    raw = yaml.safe_load(propose_config(xml))
    raw["frame"] = [2 ** -0.5, 2 ** -0.5, 0.0, 0.0]  # 90 deg about x: lying on its side
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    robot = load_robot(xml, cfg)
    assert abs(standing_up(robot)[2]) < 0.1
    (row,) = verify_robot(robot, clips=("stand",))
    assert not row.passed and row.figures["tilt_deg"] > 80
    assert any("trunk" in what and "`frame:`" in change for what, change in row.failures)


def test_ball_feet_fail_standing_in_one_line_that_says_why(tmp_path):
    """Gymnasium's humanoid stands on two spheres: its CoM is outside the (zero-area) support
    from t=0, whatever the config. The row says so, and that no config change helps."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml("zup", feet="ball"))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    assert max(sole_areas(robot).values()) < SOLE_AREA_MIN_M2
    (row,) = verify_robot(robot, clips=("stand",))
    assert not row.passed
    (what, change), = [f for f in row.failures if f[0].startswith("cannot stand")]
    assert "both feet touch the floor at a point" in what and "no config change" in change


def test_flat_feet_have_their_sole_area(tmp_path):
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml("zup"))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    areas = sole_areas(load_robot(xml, cfg))
    assert all(abs(a - 0.2 * 0.08) < 1e-3 for a in areas.values())  # the 200 x 80 mm foot boxes


def test_a_motor_too_weak_for_a_clip_fails_it_in_one_line_with_both_torques(tmp_path):
    """dm_control's humanoid drives its ankles with 20 N m motors; its bow needs 26 N m there,
    and the row said only "raise actuators kp / force", which the config cannot do past the
    MJCF's motor. The row names the joint, the torque it needs and the one its motor gives, after
    the repair (which pulls the CoM over the feet) has been tried. A 1 N m ankle still stands:
    the proposal stands its CoM over it (``propose._shift_stance``)."""
    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml("zup", motors=True).replace('joint="lankle_y" gear="50"', 'joint="lankle_y" gear="1"'))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    stand, bow = verify_robot(robot, clips=("stand", "bow"))
    assert stand.passed, stand.failures
    (what, change), = [f for f in bow.failures if f[0].startswith("the MJCF's own motors cannot do it")]
    need = float(what.split("lankle_y needs ")[1].split(" N m")[0])
    assert need > 1.0 and "its motor gives 1.0 N m" in what and "no config change" in change
    (note,) = [n for n in bow.notes if n.startswith("the raw retarget failed")]
    assert "repaired:" in note
    assert not bow.passed and bow.figures["physics"].startswith("failed, repaired")


def test_a_configured_pair_that_touches_is_not_proposed_again():
    """`--verify` told the GR1 to add its hand-thigh pairs, which the proposal had configured:
    a configured pair that touches says the IK could not keep it apart; an unconfigured one is
    proposed."""
    from humotion.retarget.verify import Row, _judge_self_collision, configured_pair

    robot = load_robot("humo20")
    assert configured_pair(robot, "l_forearm", "torso") and configured_pair(robot, "torso", "l_forearm")
    assert not configured_pair(robot, "l_forearm", "r_thigh")
    # Named geoms (dm_control's CMU: lfemur_upper on body lfemur) are matched by their bodies.
    worst = [{"geoms": ["l_forearm/geom7", "torso/geom2"], "bodies": ["l_forearm", "torso"], "frames": 3, "depth_mm": 4.0},
             {"geoms": ["l_forearm/geom7", "r_thigh/geom30"], "bodies": ["l_forearm", "r_thigh"], "frames": 1, "depth_mm": 2.0},
             {"geoms": ["l_forearm_capsule", "chest_box"], "bodies": ["l_forearm", "torso"], "frames": 1, "depth_mm": 1.0}]
    row = Row("stand")
    _judge_self_collision(row, robot, {"self_collision_frames": 3, "self_collision_worst": worst})
    hints = " ".join(h for _, h in row.failures)
    assert "add these pairs to collision_pairs: l_forearm/geom7-r_thigh/geom30" in hints
    assert "torso/geom2 (4 mm deep), l_forearm_capsule-chest_box (1 mm deep) are in collision_pairs already" in hints
    assert "add these pairs to collision_pairs: l_forearm/geom7-torso" not in hints
    assert "l_forearm_capsule-chest_box (1 mm deep)" in hints and "chest_box," not in hints
    clean = Row("stand")
    _judge_self_collision(clean, robot, {"self_collision_frames": 0, "self_collision_worst": []})
    assert not clean.failures


def test_a_gesture_too_fast_for_the_servos_passes_as_planned_and_says_so():
    """dm_control's humanoid raised its arms at the human's pace and needed 2.55x its 20 N m
    ankle motor for five frames; `humotion plan` would have slowed it 1.07x, and the row failed
    it with "no config change". A gesture whose raw retarget fails is judged as planned
    (retimed to the servos' limits, repaired where that fails), and the row says how; the stand
    is judged as retargeted."""
    from dataclasses import replace

    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.verify import verify_clip
    from humotion.sim.check import check
    from humotion.sim.scene import build_sim_robot

    robot = load_robot("humo20")
    rt, sim = Retargeter(robot), build_sim_robot(robot)
    up = load_verify_clips(("arms-up",))[0]
    fast = replace(up, fps=up.fps * 4)  # the same path in a quarter of the time
    assert not check(rt(fast).motion, sim).passed
    row = verify_clip(robot, rt, fast, sim)
    assert row.figures["physics"].startswith("passed, retimed") and row.figures["stretch"] > 1.2, row.notes
    assert not [w for w, _ in row.failures if "physics" in w or "motor" in w]
    (note,) = [n for n in row.notes if n.startswith("the raw retarget failed the physics check")]
    assert "slower where" in note and "binds" in note
    stand = load_verify_clips(("stand",))[0]
    still = verify_clip(robot, rt, replace(stand, fps=stand.fps * 4), sim)
    assert still.figures["stretch"] is None and still.figures["physics"] in ("passed", "failed")



def test_arms_that_lag_at_the_speed_limits_are_judged_on_the_clip_played_slower():
    """The Menagerie OP3's walk ran every leg joint at its servos' 4.61 rad/s and its arms lagged
    15.1 deg behind the human's swing: the row blamed the arm targets. A speed-bound retarget's
    arms are judged on the clip played SLOWER times slower, and a note gives both figures."""
    import re
    from dataclasses import replace

    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.verify import ARM_DEG, verify_clip
    from humotion.sim.scene import build_sim_robot

    robot = load_robot("humo20")
    rt, sim = Retargeter(robot), build_sim_robot(robot)
    walk = load_verify_clips(("walk",))[0]
    fast = replace(walk, fps=walk.fps * 3)  # humo20's legs at their speed limits
    assert rt(fast).metrics.max_velocity_ratio > 0.99
    row = verify_clip(robot, rt, fast, sim)
    (note,) = [n for n in row.notes if n.startswith("arms judged at 1/2 speed")]
    full, slow = (float(x) for x in re.findall(r"([0-9.]+) deg", note))
    assert full > ARM_DEG >= slow and abs(row.figures["arm_deg"] - slow) < 0.05
    assert not [w for w, _ in row.failures if "arm" in w]

def test_a_pose_eased_to_what_weak_shoulders_hold_is_judged_on_the_plan(tmp_path):
    """A motor-driven test humanoid whose shoulders get 70 % of what holding a T-pose takes: the
    plan eases the arms down until they hold them, and the row judges the arms of that plan (not
    of the raw retarget, which met the human's): they fail, saying the plan eased them for the
    shoulder's torque and that no config change helps."""
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.verify import verify_clip
    from humotion.sim import scenarios
    from humotion.sim.holding import holding_torques
    from humotion.sim.scene import build_sim_robot

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml("zup", motors=True))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    rt, sim = Retargeter(robot), build_sim_robot(robot)
    tpose = load_verify_clips(("t-pose",))[0]
    raw = rt(tpose)
    shoulders = [j for j in sim.joint_names if j.endswith("sho_x")]
    cols = [sim.joint_names.index(j) for j in shoulders]
    need = np.abs(holding_torques(sim, sim.model_qpos(raw.motion)[-1:], cols)).min()
    weak = scenarios.weakened(sim, shoulders, 0.7 * need)
    row = verify_clip(robot, rt, tpose, weak)
    (note,) = [n for n in row.notes if n.startswith("the raw retarget failed")]
    assert "eased" in note and "sho_x needed" in note, note
    assert not [f for f in row.failures if " arm " in f[0]]  # the robot's limit, not the config's
    (what, change), = [f for f in row.limits if " arm " in f[0]]
    assert "as planned" in what and "as retargeted" in what and "sho_x" in what, what
    assert change.startswith("no config change") and "stronger" in change
    assert verdict(row) in ("yes, robot-limited", "NO")
    assert "the robot's limit, not the config's" in format_table([row])
    assert row.figures["arm_deg"] > 15.0


def test_motor_ranges_beyond_any_motor_are_said_to_check_nothing(tmp_path):
    """robosuite's GR1T2 gives its motors +-20000 N m: the torque check read 0.00 of the limits,
    a pass for nothing. The proposal and `--verify` say the limits check nothing."""
    from humotion.sim.actuators import UNREAL_FORCE

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml("zup", motors=True).replace('gear="50"', 'gear="20000"'))
    text = propose_config(xml)
    assert "beyond any humanoid's motor" in text and "checks nothing" in text
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(text)
    (stand,) = verify_robot(load_robot(xml, cfg), clips=("stand",))
    (note,) = [n for n in stand.notes if "beyond any humanoid's motor" in n]
    assert f"{20000:.4g} N m" in note and UNREAL_FORCE < 20000


def test_an_arm_its_joint_ranges_stop_short_of_the_clip_is_out_of_reach(tmp_path):
    """T-posed shoulders that lower the arms but cannot raise them above the horizontal: arms up
    stops about 30 deg short of the human's (the elbows bend up as far as they reach). The row
    fails, names the shoulder at its range end and says no config change helps (not "check the
    frames")."""
    import re

    text = re.sub(r'(name="lsho_x" axis="[^"]*") range="-2 2"', r'\1 range="-2 0"', humanoid_xml("zup"))
    xml = tmp_path / "bot.xml"
    xml.write_text(re.sub(r'(name="rsho_x" axis="[^"]*") range="-2 2"', r'\1 range="0 2"', text))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    (up,) = verify_robot(load_robot(xml, cfg), clips=("arms-up",))
    assert up.figures["arm_deg"] > 15.0
    assert not [f for f in up.failures if " arm " in f[0]]
    (what, change), = [f for f in up.limits if " arm " in f[0]]
    assert "out of the arm's reach" in what and "sho_x at its" in what, what
    assert change.startswith("no config change"), change
    assert verdict(up) == ("yes, robot-limited" if up.passed else "NO")


def test_a_model_whose_limbs_cannot_collide_says_self_collision_was_not_measured(tmp_path):
    """MuJoCo Playground's 'feet only' H1 collides its feet with the floor and nothing else: the
    row read "self-collision in n/a frames -> see retarget_metrics.json". It says the figure was
    not measured, why, and what would measure it."""
    box = '<geom type="box" pos="0.0500 0.0000 -0.0500" size="0.1000 0.0400 0.0150"/>'
    text = humanoid_xml().replace(box, box.replace("<geom ", '<geom contype="1" conaffinity="0" '))
    text = text.replace('<compiler angle="radian"/>',
                        '<compiler angle="radian"/><default><geom contype="0" conaffinity="0"/></default>')
    xml = tmp_path / "bot.xml"
    xml.write_text(text)
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml))
    (row,) = verify_robot(load_robot(xml, cfg), clips=("stand",))
    assert row.figures["self_collision_frames"] is None and not row.passed
    (what, change), = [f for f in row.failures if "self-collision" in f[0]]
    assert what == "self-collision not measured: no two geoms can collide", what
    assert "collision geoms" in change
