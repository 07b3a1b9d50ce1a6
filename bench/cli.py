"""The ``enginebench`` command line: one module per subcommand.

Each module in :data:`COMMANDS` exposes ``NAME``, ``add_parser(subparsers)`` and
``run(args) -> int``; adding ``identify``, ``predict``, ``monitor`` or ``theory`` is one more module
and one more entry here.  A module may also declare ``SCENARIO_FIELDS`` (a tuple of
:class:`bench.schema.Field`): the top-level scenario sections it reads (``identification:``,
``monitoring:``, ``expect:``).  :func:`scenario_schema` registers them all, and every command
loads scenarios with that schema (``args.schema``), so a section is valid everywhere once one
command declares it, and unknown sections stay errors.  With no arguments the CLI runs the main job on its embedded default
(:func:`bench.cmd_simulate.default_job`).

Every user mistake (:class:`~bench.errors.BenchError`, including argument errors) prints one line
``enginebench: error: ...`` on stderr and exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from types import ModuleType

from . import __version__, cmd_identify, cmd_monitor, cmd_predict, cmd_simulate, cmd_theory
from .errors import BenchError
from .scenario import SCENARIO_SCHEMA
from .schema import Section

__all__ = ["COMMANDS", "build_parser", "main", "scenario_schema", "UsageError"]

PROG = "enginebench"

#: Subcommand modules, in the order of ``enginebench --help``.
COMMANDS: tuple[ModuleType, ...] = (cmd_simulate, cmd_identify, cmd_predict, cmd_monitor, cmd_theory)


class UsageError(BenchError):
    """A command-line argument error."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def scenario_schema() -> Section:
    """:data:`bench.scenario.SCENARIO_SCHEMA` plus every command's ``SCENARIO_FIELDS``."""
    extra = [f for module in COMMANDS for f in getattr(module, "SCENARIO_FIELDS", ())]
    return SCENARIO_SCHEMA.with_fields(*extra)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    parser = _Parser(prog=PROG, description="FMU test bench for engine identification and fault "
                     "detection. With no arguments: simulate the embedded default scenario.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        module.add_parser(sub)
    parser.set_defaults(schema=scenario_schema())
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 on a user error.
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        if not args_list:
            return cmd_simulate.default_job(scenario_schema())
        args = build_parser().parse_args(args_list)
        if args.command is None:
            raise UsageError("a command is required")
        return int(args.run(args))
    except BenchError as exc:
        message = " ".join(str(exc).split())
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
