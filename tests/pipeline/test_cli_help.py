"""Every command's --help: each default shown once and right, flags without "(default: False)"."""

import argparse
import re

import pytest

from humotion.pipeline.cli import HelpFormatter, build_parser, main


def _commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


COMMANDS = _commands()


def _option_help(parser, action) -> str:
    """One option's lines of --help (option strings, help, defaults filled in), on one line."""
    return " ".join(parser._get_formatter()._format_action(action).split())


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_command_uses_the_one_formatter(name):
    assert COMMANDS[name].formatter_class is HelpFormatter


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_each_default_is_shown_once_and_never_none_or_false(name):
    parser = COMMANDS[name]
    text = parser.format_help()
    assert "(default: None)" not in text and "(default: False)" not in text
    for action in parser._actions:
        shown = _option_help(parser, action)
        assert shown.count("(default") + shown.count("; default") <= 1, shown
        if action.nargs == 0:  # a flag: its default is "off", nothing to show
            assert "(default: False)" not in shown and "(default: True)" not in shown, shown
        elif action.default not in (None, argparse.SUPPRESS):
            assert "default" in shown, f"{name} {action.option_strings}: default {action.default!r} not shown"


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_written_default_agrees_with_the_real_one(name):
    parser = COMMANDS[name]
    for action in parser._actions:
        if action.default in (None, argparse.SUPPRESS) or action.nargs == 0:
            continue
        m = re.search(r"default:? ([^,;:)]+)", _option_help(parser, action))
        assert m and _same(m.group(1).strip(), action.default), (name, action.option_strings, m and m.group(0))


def _same(written: str, default) -> bool:
    if isinstance(default, (int, float)):
        try:
            return float(written) == float(default)
        except ValueError:
            return False
    return written == str(default)


def test_evaluate_shows_its_defaults():
    text = " ".join(COMMANDS["evaluate"].format_help().split())
    assert "(default: 50)" in text and "(default: 0)" in text


def test_stream_help_is_not_doubled(capsys):
    text = " ".join(COMMANDS["stream"].format_help().split())
    assert "(default: the map's, 125)" in text and "(default: the map's) (default" not in text


def test_defaults_written_in_words_match_their_constants():
    from humotion.hardware.servo_map import load_servo_map
    from humotion.pipeline.planner import PLAN_TEMPERATURE
    from humotion.sim.settings import default_settings

    plan = " ".join(COMMANDS["plan"].format_help().split())
    assert f"(default: {PLAN_TEMPERATURE:g})" in plan
    assert f"fidelity.max_stretch, {default_settings().fidelity.max_stretch:g})" in plan
    stream = " ".join(COMMANDS["stream"].format_help().split())
    assert f"the map's, {load_servo_map().control_rate_hz:g})" in stream


def test_descriptions_keep_their_lines_and_examples_but_wrap_long_prose(monkeypatch):
    f = HelpFormatter("prog", width=40)
    example = "  humotion plan humotion/assets/keyframes/wave.yaml --out plan"  # longer than 40: kept
    text = f._fill_text("examples:\n" + example, 40, "")
    assert text == "examples:\n" + example
    wrapped = f._fill_text("word " * 30 + "\n\nnext paragraph", 40, "")
    assert max(len(line) for line in wrapped.splitlines()) <= 40 and wrapped.endswith("\n\nnext paragraph")
    monkeypatch.setenv("COLUMNS", "80")
    for command in COMMANDS.values():  # no prose line of any --help runs past an 80-column terminal
        for line in command.format_help().splitlines():
            assert line.startswith(" ") or len(line) <= 80, line


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().err


def test_sample_and_plan_draw_at_the_same_temperature_by_default():
    """One model, one default: `sample` used 1 where `plan` used 3."""
    from humotion.model.config import SAMPLING_TEMPERATURE
    from humotion.pipeline.cli import build_parser

    parser = build_parser()
    sample = parser.parse_args(["sample", "x.npz"])
    assert sample.temperature == SAMPLING_TEMPERATURE
    from humotion.pipeline.planner import PLAN_TEMPERATURE

    assert PLAN_TEMPERATURE == SAMPLING_TEMPERATURE


def test_plan_sample_and_evaluate_share_the_guidance_and_smoothing_defaults():
    from humotion.model.config import SMOOTHING_S
    from humotion.pipeline.cli import build_parser

    parser = build_parser()
    args = {c: parser.parse_args(a) for c, a in (("plan", ["plan", "wave", "--out", "o"]), ("sample", ["sample", "x.npz"]),
                                                   ("evaluate", ["evaluate"]))}
    assert {a.guidance for a in args.values()} == {1.0}
    assert args["sample"].smoothing == args["evaluate"].smoothing == SMOOTHING_S
