"""The ``enginebench`` command line: one module per subcommand.

Each module in :data:`COMMANDS` exposes ``NAME``, ``add_parser(subparsers)`` and
``run(args) -> int``; a new command is one more module and one more entry here.  Commands parse,
call and print: the numbers and their serialisation belong to the packages' result objects.  With
no arguments the CLI runs the main job: the embedded default suite (:func:`bench.cmd_run.default_suite`).

Every user mistake (:class:`~bench.errors.BenchError`, including argument errors) prints one line
``enginebench: error: ...`` on stderr and exits with status 2, without a traceback.  A reader of
stdout that goes away early (``| head -1``) ends the command quietly with status 141.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

from . import (__version__, cmd_export, cmd_identify, cmd_monitor, cmd_predict, cmd_run,
               cmd_simulate, cmd_theory, cmd_validate)
from ._cmdutil import positive_int
from .errors import BenchError, FmuBuildError
from .threads import DEFAULT_THREADS, THREADS_ENV, thread_count, thread_limit

__all__ = ["COMMANDS", "build_parser", "main", "UsageError"]

PROG = "enginebench"

#: Subcommand modules, in the order of ``enginebench --help``.
COMMANDS: tuple[ModuleType, ...] = (cmd_run, cmd_simulate, cmd_identify, cmd_predict, cmd_monitor,
                                     cmd_theory, cmd_validate, cmd_export)


_THREADS_HELP = (f"BLAS threads of the command (default ${THREADS_ENV}, else {DEFAULT_THREADS}: "
                 "more were no faster, and slower beside other jobs)")


class UsageError(BenchError):
    """A command-line argument error."""


class _Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    parser = _Parser(prog=PROG, description="FMU test bench for engine identification and fault "
                     "detection. With no arguments: run the embedded default suite of virtual tests.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.add_argument("--threads", type=positive_int, metavar="N", help=_THREADS_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in COMMANDS:
        p = module.add_parser(sub)
        if p is not None:  # also after the command; SUPPRESS keeps a value given before it
            p.add_argument("--threads", type=positive_int, metavar="N",
                           default=argparse.SUPPRESS, help=_THREADS_HELP)
    return parser


def _run_with_threads(run: Callable[[], int], option: int | None) -> int:
    """``run()`` under :func:`bench.threads.thread_limit` of ``--threads`` (or its default)."""
    with thread_limit(thread_count(option)):
        return int(run())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 on a user error, 130 on Ctrl-C, 141 when stdout's reader went away.
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    try:
        if not args_list:
            status = _run_with_threads(cmd_run.default_suite, None)
        else:
            args = build_parser().parse_args(args_list)
            if args.command is None:
                raise UsageError("a command is required")
            status = _run_with_threads(lambda: args.run(args), args.threads)
        sys.stdout.flush()  # a reader gone early shows here, not in the interpreter's last flush
        return status
    except (BenchError, FmuBuildError) as exc:
        message = " ".join(str(exc).split())
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader of stdout went away (`enginebench identify ... | head -1`); every command
        # writes its files before it prints, so they are complete.  Stop quietly (stdout onto
        # devnull, or the interpreter's last flush raises again) with 141 = 128 + SIGPIPE, the
        # status of a C filter killed by the same pipe: `set -o pipefail` sees the cut.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
        except (OSError, ValueError):  # stdout without a file descriptor (captured)
            pass
        return 141
