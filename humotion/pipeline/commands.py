"""Pipeline commands: ``humotion plan`` and ``humotion demo``."""

from __future__ import annotations

from pathlib import Path

from humotion.pipeline.bundled import bundled_keyframes, resolve_keyframes


def register(sub) -> None:
    p = sub.add_parser(
        "plan",
        help="keyframes in, a validated robot plan out",
        description="Synthesize candidate motions through the keyframes with the model, retarget each onto the "
        "robot, check each in physics, keep the best that passes (or repair it), and write plan.npz, plan.json "
        "and report.html.\n\n"
        "verdict: passed (safe in physics and faithful to the keys), unsafe, or unfaithful (which key, which "
        "joint, by how much).\n"
        "exit codes: 0 passed, 1 unsafe or unfaithful (still written, with reasons), 2 bad input.\n\n"
        "examples:\n"
        "  humotion plan wave --robot humo20 --out wave-plan\n"
        "  humotion plan humotion/assets/keyframes/bow.yaml --robot my_robot.xml --config my_robot.yaml --samples 16 --out plan\n"
        "  humotion plan ../shared/data/bandai-namco-1/data/dataset-1_bow_happy_001.bvh --out bow-plan",
    )
    p.add_argument("keyframes", help="keyframe YAML file (see the README's keyframe reference), the name of a "
                   f"bundled one ({', '.join(bundled_keyframes())}), or a recorded "
                   "motion (.bvh, CMU .txt, Motion .npz) to retarget for playback, check and repair")
    p.add_argument("--robot", default="humo20", help="robot name (humo20, op3, g1) or an MJCF path")
    p.add_argument("--config", default=None, help="robot retarget config YAML (default: the bundled one of a robot "
                   "name, else retarget.yaml beside the MJCF)")
    p.add_argument("--action", default=None, help="action label for the model, e.g. bow, wave-right-hand (see "
                   "`humotion info`; default: the file's)")
    p.add_argument("--samples", type=int, default=8, help="candidate motions to synthesize")
    p.add_argument("--seed", type=int, default=0, help="random seed; the same seed gives the same plan")
    p.add_argument("--temperature", type=float, default=None,
                   help="model sampling temperature; above 1 the candidates differ more (default: 1)")
    p.add_argument("--guidance", type=float, default=1.0,
                   help="classifier-free guidance scale for the action label (default 1: the plain conditional model)")
    p.add_argument("--out", required=True, help="output folder (created)")
    p.add_argument("--no-render", action="store_true", help="skip the MP4 and plots (faster)")
    p.add_argument("--no-repair", action="store_true", help="do not try to repair a failing plan")
    p.add_argument("--max-stretch", type=float, default=None,
                   help="how many times the asked duration the plan may take before it is unfaithful "
                        "(default: the check settings' fidelity.max_stretch, 1.25)")
    p.set_defaults(func=run_plan)

    p = sub.add_parser(
        "demo",
        help="run the whole pipeline on bundled files only",
        description="Bundled keyframes -> plan -> report -> a stream over the virtual servo bus, "
        "using only files that ship with humotion, writing only into one output folder.\n\n"
        "example: humotion demo --out humotion-demo",
    )
    p.add_argument("--out", default="humotion-demo", help="output folder (created)")
    p.add_argument("--keyframes", default="wave", help="bundled keyframes name or a keyframe file")
    p.add_argument("--samples", type=int, default=4, help="candidate motions")
    p.set_defaults(func=run_demo)


def _robot(args):
    from humotion.retarget.robots import load_robot

    return load_robot(args.robot, config=args.config)


def run_plan(args) -> int:
    from humotion.fileio import prepare_out_dir
    from humotion.model.sampling import check_guidance
    from humotion.pipeline.planner import PLAN_TEMPERATURE, plan
    from humotion.pipeline.summary import print_table

    if args.samples < 1:
        from humotion.errors import InputError

        raise InputError("--samples must be at least 1", field="--samples")
    temperature = PLAN_TEMPERATURE if args.temperature is None else args.temperature
    guidance = check_guidance(args.guidance, field="--guidance")  # before the output folder exists
    prepare_out_dir(args.out)
    result = plan(resolve_keyframes(args.keyframes), _robot(args), action=args.action, samples=args.samples,
                  seed=args.seed, out=args.out, render=not args.no_render, repair=not args.no_repair,
                  temperature=temperature, guidance=guidance, max_stretch=args.max_stretch)
    print_table(result.summary(), Path(args.out))
    return 0 if result.passed else 1  # exit 0 only when safe and faithful


def run_demo(args) -> int:
    from humotion.fileio import prepare_out_dir
    from humotion.pipeline.demo import demo

    prepare_out_dir(args.out)
    return demo(args.out, keyframes=resolve_keyframes(args.keyframes), samples=args.samples)
