"""``plan()``: keyframes in, a validated robot plan out.

Steps: read the keyframe file -> synthesize N candidate human motions with the model (the
keyframes are kept exactly) -> retarget each onto the robot -> check each in physics -> pick
the best that passes; when none passes, repair the best one (CoM-over-support IK and
slowing torque-limited segments) and check again. A plan that still fails is written with
``passed: false`` and the reasons, never passed.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from humotion import __version__
from humotion.errors import ModelError
from humotion.motion.feet import plant_feet, planted_intervals
from humotion.motion.interpolate import interpolate_missing
from humotion.motion.motion import Motion
from humotion.motion.preprocess import resample
from humotion.pipeline.keyframes import Keyframes, load_keyframes
from humotion.pipeline.plan_file import Plan


@dataclass
class Candidate:
    """One synthesized motion carried through retargeting and the check."""

    index: int
    human: Motion
    robot_motion: object
    metrics: dict
    validation: object

    def score(self) -> tuple:
        return validation_key(self.validation)

    def row(self) -> dict:
        v = self.validation
        return {
            "candidate": self.index,
            "passed": bool(v.passed),
            "min_margin_m": round(float(v.min_margin_m), 4),
            "max_torque_ratio": round(float(v.max_torque_ratio), 3),
            "fell_at_s": v.fell_at_s,
            "hand_error_mm": self.metrics.get("hand_error_mean_mm"),
            "reasons": "; ".join(v.reasons[:2]),
        }


PLAN_TEMPERATURE = 3.0  # candidates 18 mm apart instead of 6.5 (wave), the model's FID_g 1.09 -> 1.11


def synthesize(kf: Keyframes, n: int, action: str | None, seed: int, model=None,
               temperature: float = 1.0) -> tuple[list[Motion], str]:
    """N full human motions through the keyframes, at the keyframe file's rate, and the name
    of what made them.

    Uses the model (``model``, or the bundled checkpoint), placing the keys on the model's
    frame rate; without a checkpoint it falls back to keyframe interpolation (one candidate)
    and warns.
    """
    from humotion.model import load_model

    if model is None:
        try:
            model = load_model()
        except ModelError as e:
            warnings.warn(f"{e}; falling back to keyframe interpolation", stacklevel=2)
            return [interpolate_missing(kf.to_partial_motion())], "interpolation"
    samples = model.sample(kf.to_partial_motion(model.fps), n=n, action=action, seed=seed, temperature=temperature)
    if abs(model.fps - kf.fps) > 1e-9:
        samples = [resample(s, kf.fps) for s in samples]
    # The model's feet drift between keys that hold them still: plant them.
    planted = planted_intervals(kf.to_partial_motion())
    return [plant_feet(s, planted) for s in samples], "model"


def plan(
    keyframes,
    robot="humo20",
    *,
    action: str | None = None,
    samples: int = 8,
    seed: int = 0,
    out=None,
    render: bool = True,
    repair: bool = True,
    max_repairs: int = 3,
    model=None,
    progress: bool = True,
    temperature: float = PLAN_TEMPERATURE,
) -> Plan:
    """Plan a robot motion from a keyframe file, or from a recorded motion.

    Args:
        keyframes: path of a keyframe YAML file, or a loaded :class:`Keyframes`; or a motion
            file (BVH, CMU .txt, Motion .npz), which is then the one candidate (retargeted for
            playback, checked, repaired when it fails).
        robot: robot name (``humo20``, ``op3``, ``g1``) or an MJCF path, or a loaded Robot.
        action: action label for the model (overrides the file's).
        samples: number of candidate motions to synthesize.
        seed: random seed (same seed, same plan).
        out: output folder for plan.npz, plan.json, report.html (None: write nothing).
        render: render the MP4 and plots for the report.
        repair: try to repair when no candidate passes.
        max_repairs: how many of the best candidates to try repairing, in order.
        model: a loaded MotionModel (default: the bundled checkpoint).
        temperature: the model's sampling temperature; above 1 the candidates differ more, so
            the physics check has a real choice (3: 2.8x the diversity, same FID and accuracy).
    Returns:
        The Plan; ``plan.passed`` says whether it is safe to play.
    """
    from humotion.retarget.ik import IkOptions
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.robots import load_robot
    from humotion.sim.check import check

    timings = {}
    t0 = time.perf_counter()
    rob = load_robot(robot) if isinstance(robot, (str, Path)) else robot
    if is_motion_file(keyframes):
        from humotion.motion.canonical import to_canonical
        from humotion.motion.io import load_motion

        recorded = to_canonical(load_motion(keyframes))
        action = action or recorded.action
        source, partial = str(keyframes), None
        timings["load_s"] = time.perf_counter() - t0
        humans, synth = [recorded], "recorded motion"
        timings["synthesize_s"] = 0.0
    else:
        kf = keyframes if isinstance(keyframes, Keyframes) else load_keyframes(keyframes)
        action = action or kf.action
        source, partial = kf.path, kf.to_partial_motion()
        timings["load_s"] = time.perf_counter() - t0
        t = time.perf_counter()
        humans, synth = synthesize(kf, samples, action, seed, model=model, temperature=temperature)
        timings["synthesize_s"] = time.perf_counter() - t

    t = time.perf_counter()
    retarget = Retargeter(rob, IkOptions(playback=True))  # the robot will play it: torque-aware limits

    def evaluate(i: int, human: Motion) -> Candidate:
        human.action = action
        result = retarget(human)
        return Candidate(i, human, result.motion, _metrics_dict(result.metrics), check(result.motion, rob))

    bar = tqdm(humans, desc="retarget + check", unit="candidate", disable=not progress, leave=False)
    candidates = [evaluate(i, human) for i, human in enumerate(bar)]
    timings["retarget_check_s"] = time.perf_counter() - t

    t = time.perf_counter()
    best, chosen_rm, chosen_v, repair_info = _choose(candidates, rob, max_repairs if repair else 0)
    if not chosen_v.passed and synth == "model":
        # Last resort: the keyframe interpolation, the smoothest motion through the keys.
        fallback = evaluate(len(candidates), interpolate_missing(partial))
        candidates.append(fallback)
        alt = _choose([fallback], rob, 1 if repair else 0)
        if validation_key(alt[2]) > validation_key(chosen_v):
            best, chosen_rm, chosen_v, repair_info = alt
            synth = "interpolation (no model candidate passed)"
    repaired = repair_info is not None
    timings["choose_repair_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0

    meta = {
        "humotion_version": __version__,
        "keyframes": source,
        "robot": getattr(rob, "name", str(robot)),
        "action": action,
        "samples": samples,
        "seed": seed,
        "temperature": temperature,
        "synthesizer": synth,
        "chosen_candidate": best.index,
        "repaired": repaired,
        "repair": repair_info,
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }
    result = Plan(
        human=best.human,
        robot_motion=chosen_rm,
        validation=chosen_v.to_dict(),
        key_mask=partial.mask if partial is not None and partial.num_frames == best.human.num_frames else None,
        retarget_metrics=best.metrics,
        candidates=[c.row() for c in candidates],
        meta=meta,
    )
    if out is not None:
        write_plan(result, out, rob, validation=chosen_v, render=render)
    return result


def is_motion_file(source) -> bool:
    """True for a path to a recorded motion (BVH, CMU .txt, Motion .npz), not keyframes."""
    from humotion.motion.io import MOTION_SUFFIXES

    return isinstance(source, (str, Path)) and Path(source).suffix.lower() in MOTION_SUFFIXES


def _choose(candidates: list[Candidate], robot, max_repairs: int):
    """(candidate, robot motion, validation, repair summary or None) of the best candidate;
    when none passes, the best ``max_repairs`` are repaired in turn until one passes, keeping
    the best attempt."""
    ranked = sorted(candidates, key=Candidate.score, reverse=True)
    best = ranked[0]
    chosen = (best, best.robot_motion, best.validation, None)
    if best.validation.passed or max_repairs < 1:
        return chosen
    from humotion.sim.repair import repair as repair_motion

    for cand in ranked[:max_repairs]:
        fixed = repair_motion(cand.robot_motion, robot)
        if validation_key(fixed.validation) > validation_key(chosen[2]):
            chosen = (cand, fixed.robot_motion, fixed.validation, fixed.summary() if hasattr(fixed, "summary") else "repaired")
        if chosen[2].passed:
            break
    return chosen


def validation_key(v) -> tuple:
    """Sort key of a Validation, best last: passing first, then staying up in physics, then the
    stability margin, then the least torque use."""
    return bool(v.passed), v.fell_at_s is None, float(v.min_margin_m), -float(v.max_torque_ratio)


def _metrics_dict(metrics) -> dict:
    if hasattr(metrics, "to_dict"):
        return metrics.to_dict()
    return dict(metrics)


def write_plan(plan: Plan, out, robot, *, validation=None, render: bool = True) -> Path:
    """plan.npz, plan.json, report.html (+ MP4 and PNGs when ``render``) into ``out``."""
    from humotion.pipeline.report import write_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan.save(out / "plan.npz")
    video, plots = None, []
    if render:
        from humotion.sim.plots import save_plots
        from humotion.sim.render import render_motion

        if validation is not None:
            plots = [Path(p).name for p in save_plots(validation, out)]
        render_motion(plan.robot_motion, robot, out / "plan.mp4", human=plan.human, width=640, height=480)
        video = "plan.mp4"
    plan.save_summary(out / "plan.json")
    write_report(out, plan.summary(), video=video, plots=plots)
    return out
