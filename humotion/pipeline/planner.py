"""``plan()``: keyframes in, a validated robot plan out.

Steps: read the keyframe file -> synthesize N candidate human motions with the model (the
keyframes are kept exactly) -> retarget each onto the robot, solving every key first so the
robot passes through it -> retime it to the robot's speed, acceleration and torque limits
(slower only where they force) -> check each in physics and measure it against its keys ->
pick the best that passes; when none is safe, repair the best one (CoM-over-support IK and
retiming) and check again. The verdict has three outcomes: ``passed`` (safe and faithful),
``unsafe`` (the physics check failed) and ``unfaithful`` (safe, but a key, the final pose or
the timing is off, named with by how much). A plan that does not pass is still written, with
the reasons, never passed.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from humotion import __version__
from humotion.errors import ModelError
from humotion.model.config import SAMPLING_TEMPERATURE
from humotion.motion.feet import plant_feet, planted_intervals
from humotion.motion.interpolate import interpolate_missing
from humotion.motion.motion import Motion
from humotion.motion.pacing import pace_between_keys
from humotion.motion.preprocess import resample
from humotion.pipeline.bundled import resolve_keyframes
from humotion.pipeline.keyframes import Keyframes, load_keyframes
from humotion.pipeline.plan_file import Plan
from humotion.progress import bar, wanted
from humotion.sim.fidelity import PASSED, Fidelity, measure_fidelity, verdict


@dataclass
class Candidate:
    """One synthesized motion carried through retargeting, retiming, the physics check and the
    fidelity measurement."""

    index: int
    human: Motion
    robot_motion: object
    metrics: dict
    validation: object
    fidelity: Fidelity
    keys: object = None
    timing: dict | None = None
    targets: object = None

    @property
    def verdict(self) -> str:
        return verdict(self.validation.passed, self.fidelity)

    def score(self) -> tuple:
        return candidate_key(self.validation, self.fidelity)

    def row(self) -> dict:
        v, f = self.validation, self.fidelity
        return {
            "candidate": self.index,
            "verdict": self.verdict,
            "safe": bool(v.passed),
            "faithful": f.faithful,
            "stretch": round(float(f.stretch), 3),
            "worst_direction_deg": None if f.worst_direction_deg is None else round(f.worst_direction_deg, 1),
            "worst_hand_error_mm": None if f.worst_hand_error_m is None else round(f.worst_hand_error_m * 1000, 1),
            "min_margin_m": round(float(v.min_margin_m), 4),
            "max_torque_ratio": None if v.max_torque_ratio is None else round(float(v.max_torque_ratio), 3),
            "fell_at_s": v.fell_at_s,
            "reasons": "; ".join((v.reasons + f.reasons)[:2]),
        }


PLAN_TEMPERATURE = SAMPLING_TEMPERATURE


def synthesize(kf: Keyframes, n: int, action: str | None, seed: int, model=None,
               temperature: float = 1.0, guidance: float = 1.0) -> tuple[list[Motion], str]:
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
    kf.check_action(model.label(action) if action else None, model.actions if model.uses_actions else None)
    samples = model.sample(kf.to_partial_motion(model.fps, "the model's"), n=n, action=action, seed=seed,
                           temperature=temperature, guidance=guidance)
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
    guidance: float = 1.0,
    max_stretch: float | None = None,
) -> Plan:
    """Plan a robot motion from a keyframe file, or from a recorded motion.

    Args:
        keyframes: path of a keyframe YAML file, the name of a bundled one (``wave``), or a
            loaded :class:`Keyframes`; or a motion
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
        temperature: the model's sampling temperature (1: the prior as trained; the bundled
            model's draws differ by themselves: APD 63 mm over 50 prediction draws).
        guidance: classifier-free guidance scale for ``action`` (1: the plain conditional
            model; above 1 pushes the candidates towards the label, at a second decoder pass).
        max_stretch: how many times the asked duration the plan may take (default: the
            settings' ``fidelity.max_stretch``, 1.25).
    Returns:
        The Plan; ``plan.verdict`` is ``passed`` (safe and faithful), ``unsafe`` or
        ``unfaithful``, and ``plan.passed`` says whether it passed.
    """
    from humotion.retarget.ik import IkOptions
    from humotion.retarget.keyposes import anchor_frames, key_frames_of
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.robots import load_robot
    from humotion.sim.settings import default_settings

    timings = {}
    t0 = time.perf_counter()
    rob = load_robot(robot) if isinstance(robot, (str, Path)) else robot
    fid_settings = default_settings().fidelity
    if max_stretch is not None:
        fid_settings = replace(fid_settings, max_stretch=float(max_stretch))
    if is_motion_file(keyframes):
        from humotion.motion.canonical import to_canonical
        from humotion.motion.io import load_motion

        recorded = to_canonical(load_motion(keyframes))
        action = action or recorded.action
        source, partial = str(keyframes), None
        # A recording has no keys: evenly spaced frames of it stand in for them.
        key_frames = anchor_frames(recorded.num_frames, recorded.fps)
        key_mask = np.zeros(recorded.mask.shape, bool)
        key_mask[key_frames] = recorded.mask[key_frames]
        asked_s = recorded.num_frames / recorded.fps
        timings["load_s"] = time.perf_counter() - t0
        humans, synth = [recorded], "recorded motion"
        timings["synthesize_s"] = 0.0
    else:
        kf = keyframes if isinstance(keyframes, Keyframes) else load_keyframes(resolve_keyframes(keyframes))
        action = action or kf.action
        source, partial = kf.path, kf.to_partial_motion()
        key_mask = partial.mask
        key_frames = key_frames_of(key_mask)
        asked_s = kf.duration
        timings["load_s"] = time.perf_counter() - t0
        t = time.perf_counter()
        humans, synth = synthesize(kf, samples, action, seed, model=model, temperature=temperature, guidance=guidance)
        timings["synthesize_s"] = time.perf_counter() - t

    t = time.perf_counter()
    # The robot will play it: keep the human's path through the keys (each key solved first),
    # the CoM over the feet, and let the retimer take the time the servos need.
    retarget = Retargeter(rob, IkOptions(playback=True, path_only=True))
    hint = [None]

    # The limbs are scaled by the keys' bones where there are keys (else by the whole motion's).
    # A synthesized motion's bones are not rigid (the v2 model's 2.7 % off, a forearm stretched
    # towards a raised-hand key): scaled by them, the robot's hand targets at the stand keys came
    # short of its arm's reach and it stood hands on hips. Between a hand-written key's elbow and
    # the stand's, the interpolation shortens the arm in most frames.
    given = key_mask if partial is not None else None

    def retargeted(i: int, human: Motion) -> Candidate:
        """The candidate through its keys on the robot (not yet retimed or checked)."""
        human.action = action
        if partial is not None:  # the keys' times, the model's path, an even pace between them
            human = pace_between_keys(human, key_frames)
        # Keys that bring the hands together (a clap) bring the robot's together too.
        result = retarget(human, key_frames, key_hint=hint[0], hand_contact=partial is not None, given=given,
                          key_joints=given)
        hint[0] = hint[0] or result.keys
        return Candidate(i, human, result.motion, _metrics_dict(result.metrics), None, None, result.keys,
                         targets=result.targets)

    def evaluate(i: int, human: Motion) -> Candidate:
        return _assess(retargeted(i, human), rob, key_mask, asked_s, fid_settings,
                       judge_final=partial is not None)

    # Retargeting, retiming and the physics check are the costly part: the smoothest candidates
    # go first (all pass through the keys), and the first one that passes ends the search.
    order = sorted(range(len(humans)), key=lambda i: _roughness(humans[i]))
    candidates, skipped = [], []
    with bar(len(order), "retarget + retime + check", "candidate", enabled=progress and wanted()) as shown:
        for i in order:
            shown.update(1)
            if candidates and candidates[-1].verdict == PASSED:
                skipped.append(i)
                continue
            candidates.append(evaluate(i, humans[i]))
    timings["retarget_check_s"] = time.perf_counter() - t

    t = time.perf_counter()
    chosen, repair_info = _choose(candidates, rob, max_repairs if repair else 0, key_mask, asked_s, fid_settings)
    fallback = None
    if chosen.verdict != PASSED and synth == "model":
        # Last resort: the keyframe interpolation, the smoothest motion through the keys.
        # Its keys are solved afresh, from every seed: the model candidates' solutions (the hint)
        # may be what failed them (a key the robot reached only on another candidate's path).
        hint[0] = None
        alt = evaluate(len(candidates), interpolate_missing(partial))
        candidates.append(alt)
        alt, alt_repair = _choose([alt], rob, 1 if repair else 0, key_mask, asked_s, fid_settings)
        if alt.score() > chosen.score():
            chosen, repair_info = alt, alt_repair
            fallback = "no model candidate passed: the plan is the keyframe interpolation"
            synth = "interpolation (no model candidate passed)"
    timings["choose_repair_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0

    f = chosen.fidelity
    meta = {
        "humotion_version": __version__,
        "keyframes": source,
        "robot": getattr(rob, "name", str(robot)),
        "action": action,
        "samples": samples,
        "seed": seed,
        "temperature": temperature,
        "guidance": guidance,
        "synthesizer": synth,
        "fallback": fallback,
        "chosen_candidate": chosen.index,
        "repaired": repair_info is not None,
        "repair": repair_info,
        "retimed": chosen.timing,
        "asked_duration_s": asked_s,
        "stretch": round(float(f.stretch), 4),
        "key_poses": chosen.keys.to_dict() if chosen.keys is not None else None,
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }
    result = Plan(
        human=chosen.human,
        robot_motion=chosen.robot_motion,
        validation=chosen.validation.to_dict(),
        key_mask=key_mask if key_mask.shape[0] == chosen.human.num_frames else None,
        retarget_metrics=chosen.metrics,
        candidates=[c.row() for c in candidates] + [
            {"candidate": i, "verdict": "not assessed: a smoother candidate passed"} for i in skipped],
        meta=meta,
        fidelity=f.to_dict(),
    )
    if out is not None:
        write_plan(result, out, rob, validation=chosen.validation, render=render, progress=progress)
    return result


def _roughness(human: Motion) -> float:
    """Mean squared joint acceleration (m^2 per frame^4) of a synthesized motion: a smoother
    candidate needs less of the servos and is tried first."""
    p = human.positions.astype(np.float64)
    return float(np.mean(np.square(np.diff(p, 2, axis=0)))) if len(p) > 2 else 0.0


def _assess(c: Candidate, robot, key_mask, asked_s: float, fid_settings, judge_final: bool = True) -> Candidate:
    """``c`` retimed to the robot's limits (only as much slower as they force), checked in
    physics and measured against its keys."""
    from humotion.sim.check import check
    from humotion.sim.retime import retime_motion

    motion, timing = retime_motion(c.robot_motion, robot, playback=False)
    timing = {k: v for k, v in timing.items() if k != "source_time_s"}
    c.robot_motion, c.timing = motion, timing
    c.validation = check(motion, robot)
    c.fidelity = measure_fidelity(robot, motion, c.human, key_mask, None if c.keys is None else c.keys.qpos,
                                  asked_s, fid_settings, targets=c.targets, judge_final=judge_final)
    return c


def is_motion_file(source) -> bool:
    """True for a path to a recorded motion (BVH, CMU .txt, Motion .npz), not keyframes."""
    from humotion.motion.io import MOTION_SUFFIXES

    return isinstance(source, (str, Path)) and Path(source).suffix.lower() in MOTION_SUFFIXES


def _choose(candidates: list[Candidate], robot, max_repairs: int, key_mask, asked_s: float, fid_settings):
    """(candidate, repair summary or None): the best candidate; when none is safe, the best
    ``max_repairs`` are repaired in turn until one passes, keeping the best attempt (a repaired
    candidate is measured against its keys again: a repair that slows the plan past the allowed
    stretch makes it unfaithful)."""
    ranked = sorted(candidates, key=Candidate.score, reverse=True)
    best, info = ranked[0], None
    if best.validation.passed or max_repairs < 1:
        return best, info
    from humotion.sim.repair import repair as repair_motion

    for cand in ranked[:max_repairs]:
        fixed = repair_motion(cand.robot_motion, robot)
        attempt = replace(cand, robot_motion=fixed.robot_motion, validation=fixed.validation)
        attempt.fidelity = measure_fidelity(robot, fixed.robot_motion, cand.human, key_mask,
                                            None if cand.keys is None else cand.keys.qpos, asked_s, fid_settings,
                                            judge_final=cand.fidelity.final_joint_error_rad is not None)
        if attempt.score() > best.score():
            best, info = attempt, fixed.summary()
        if best.verdict == PASSED:
            break
    return best, info


def candidate_key(v, fidelity: Fidelity) -> tuple:
    """Sort key of a candidate, best last: passing (safe and faithful) first, then safe, then
    faithful, then staying up in physics, the stability margin, the least torque use."""
    faithful = fidelity.faithful is not False
    return (bool(v.passed) and faithful, bool(v.passed), faithful, v.fell_at_s is None,
            float(v.min_margin_m), -float(v.max_torque_ratio or 0.0))  # None: no joint compared


def _metrics_dict(metrics) -> dict:
    if hasattr(metrics, "to_dict"):
        return metrics.to_dict()
    return dict(metrics)


def write_plan(plan: Plan, out, robot, *, validation=None, render: bool = True, progress: bool = False) -> Path:
    """plan.npz, plan.json, report.html (+ MP4 and PNGs when ``render``) into ``out``;
    ``progress``: a bar while the video renders (where a terminal shows it)."""
    from humotion.pipeline.report import write_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan.save(out / "plan.npz")
    video, plots = None, []
    if render:
        from humotion.sim.plots import save_plots
        from humotion.sim.render import HEIGHT, WIDTH, render_motion

        if validation is not None:
            plots = [Path(p).name for p in save_plots(validation, out)]
        render_motion(plan.robot_motion, robot, out / "plan.mp4", human=plan.human, width=WIDTH, height=HEIGHT,
                      progress=progress and wanted())
        video = "plan.mp4"
    plan.save_summary(out / "plan.json")
    write_report(out, plan.summary(), video=video, plots=plots)
    return out
