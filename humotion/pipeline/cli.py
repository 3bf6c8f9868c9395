"""The ``humotion`` command line.

Each stage owns its subcommands in ``humotion/<stage>/cli.py`` through a
``register(subparsers)`` function that adds parsers with ``set_defaults(func=run)``, where
``run(args) -> int`` returns the exit code. This module only collects them and maps errors to
exit codes scripts can trust: 0 ok, 1 a plan or check did not pass (unsafe or unfaithful), 2 bad
input, 3 a hardware fault, 4 a degraded stream (below the asked rate), 128 + N stopped by signal N
(130 Ctrl-C, 143 SIGTERM, 129 SIGHUP).

Every command's ``--help`` goes through :class:`HelpFormatter` (whatever formatter a stage names),
so defaults read the same everywhere. Building the parser imports each stage's ``cli`` module
only: those import torch, mujoco and mink inside their run functions, so ``humotion --help``
loads none of them.
"""

from __future__ import annotations

import argparse
import copy
import importlib
import sys
import textwrap

from humotion import __version__
from humotion.errors import HardwareError, HumotionError, InputError, ValidationFailed

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_HARDWARE = 0, 1, 2, 3

# Stage modules that contribute subcommands; a stage not yet present is skipped.
STAGE_CLIS = (
    "humotion.pipeline.commands",
    "humotion.pipeline.teach",
    "humotion.pipeline.export",
    "humotion.pipeline.info",
    "humotion.motion.cli",
    "humotion.model.cli",
    "humotion.retarget.cli",
    "humotion.sim.cli",
    "humotion.hardware.cli",
)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """The ``--help`` of every command.

    * Descriptions and epilogs keep their line breaks; a line that starts with a space (an
      example, a list item) is printed as written, a longer one is wrapped to the terminal.
    * Each option's default is shown once: ``(default: X)`` is added after its help unless the
      help already names its default (``default: the map's``), the option is a flag (its default
      is "off"), or it has no default (None).
    """

    def _fill_text(self, text, width, indent):
        lines = []
        for line in text.splitlines():
            if line[:1].isspace() or len(indent + line) <= width:
                lines.append(indent + line)
            else:
                lines += textwrap.wrap(line, width, initial_indent=indent, subsequent_indent=indent)
        return "\n".join(lines)

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text or not self._has_default(action):
            return text
        return f"{text} (default: %(default)s)"

    def _format_action(self, action):
        if not action.help and self._has_default(action):  # argparse prints nothing for an option without help
            action = copy.copy(action)
            action.help = "(default: %(default)s)"
        return super()._format_action(action)

    @staticmethod
    def _has_default(action) -> bool:
        """An option whose default is worth showing: not a flag, not None."""
        return action.nargs != 0 and action.default not in (None, argparse.SUPPRESS)


class _CommandParser(argparse.ArgumentParser):
    """A subcommand's parser: always :class:`HelpFormatter`."""

    def __init__(self, *args, formatter_class=None, **kwargs):
        super().__init__(*args, formatter_class=HelpFormatter, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="humotion",
        description="Keyframes in, a motion a real humanoid robot can perform out.",
        epilog="Run `humotion demo` for the whole pipeline on bundled files, "
        "`humotion COMMAND --help` for one command.",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"humotion {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_CommandParser)
    for name in STAGE_CLIS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name == name:
                continue
            raise
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)  # no command is a usage error, as argparse's own
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"humotion {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ValidationFailed as e:
        print(f"humotion {args.command}: failed: {e}", file=sys.stderr)
        return EXIT_FAILED
    except HardwareError as e:
        print(f"humotion {args.command}: hardware fault: {e}", file=sys.stderr)
        return EXIT_HARDWARE
    except HumotionError as e:
        print(f"humotion {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"humotion {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
