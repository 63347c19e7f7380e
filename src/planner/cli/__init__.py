"""The ``cleanplan`` command line: a thin layer over the library.

Every command is a function of the library that a user can call from Python too;
this package only parses arguments, maps exceptions to exit codes and prints.
Results go to stdout; messages, progress and warnings go to stderr.

Exit codes (``docs/formats.md``): 0 done, 1 internal error, 2 usage or malformed
input, 3 demonstration rejected, 4 infeasible, 5 some batch jobs failed.

Modules: :mod:`.parser` (options, help texts, examples), :mod:`.settings` (``--set``
overrides), :mod:`.errors` (exit codes, :class:`UsageError`), :mod:`.output` (stdout and
stderr), :mod:`.files` (every output path checked before any work, all outputs written
only when the command succeeds), and the commands by concept: :mod:`.extraction_commands`
(extract, synthesize, score), :mod:`.plan_commands` (plan, check), :mod:`.reach_commands`
(reach), :mod:`.export_commands` (export), :mod:`.view_commands` (view) and
:mod:`.chain_commands` (batch, demo). The entry point of the console script is :func:`main`.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import traceback
from collections.abc import Sequence

from .. import interrupts
from ..console import who
from ..threads import one_blas_thread
from .chain_commands import cmd_batch, cmd_demo
from .errors import (
    EXIT_BATCH_FAILED,
    EXIT_INFEASIBLE,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_REJECTED,
    EXIT_USAGE,
    UsageError,
)
from .export_commands import cmd_export
from .extraction_commands import cmd_extract, cmd_score, cmd_synthesize
from .files import WRITE_ERRNOS, cannot_write, refuse_empty_values, staged_outputs
from .output import eprint, quiet_warnings
from .parser import COMMAND_NAMES, build_parser, join_vector_values
from .plan_commands import cmd_check, cmd_plan
from .reach_commands import cmd_reach
from .view_commands import cmd_view

__all__ = [
    "EXIT_BATCH_FAILED",
    "EXIT_INFEASIBLE",
    "EXIT_INTERNAL",
    "EXIT_OK",
    "EXIT_REJECTED",
    "EXIT_USAGE",
    "UsageError",
    "build_parser",
    "cmd_batch",
    "cmd_check",
    "cmd_demo",
    "cmd_export",
    "cmd_extract",
    "cmd_plan",
    "cmd_reach",
    "cmd_score",
    "cmd_synthesize",
    "cmd_view",
    "main",
]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cleanplan`` console script; returns the exit code."""
    try:  # the first imports take about a second: a Ctrl-C there is one line too
        from extraction.errors import ExtractionError

        from ..errors import PlanningError

        parser = build_parser()
        args = parser.parse_args(join_vector_values(sys.argv[1:] if argv is None else argv))
    except KeyboardInterrupt:
        eprint(f"{who(None if argv is None else list(argv))}: interrupted")
        return 130
    if not getattr(args, "command", None):
        eprint(
            f"cleanplan: error: give a command ({', '.join(COMMAND_NAMES)}); 'cleanplan "
            "--help' lists them"
        )
        return EXIT_USAGE
    debug = bool(getattr(args, "debug", False))
    # SIGTERM (a job scheduler's stop, `timeout`): unwind like an interrupt, so the staged
    # outputs are discarded and a batch stops its workers and releases its folder (its
    # pool workers start with SIGTERM blocked and install their own handler)
    previous = previous_int = None
    interrupts.reset()
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            # the same KeyboardInterrupt, recorded: an interrupt a library swallowed or
            # turned into an error of its own is still reported as one
            previous_int = signal.signal(signal.SIGINT, interrupts.on_sigint)
    try:
        refuse_empty_values(args)
        with quiet_warnings(), staged_outputs(args), one_blas_thread():
            code = int(args.func(args))  # a failed check's report is a result: kept
            if interrupts.terminated():  # swallowed on its way: its outputs are not kept
                raise Terminated
            return code
    except (ExtractionError, PlanningError, UsageError) as exc:
        if interrupts.terminated():  # a SIGTERM that came out as a package's error
            return _terminated(args.command)
        eprint(f"cleanplan {args.command}: {_one_line(exc)}")
        if debug:
            traceback.print_exc()
        return int(getattr(exc, "exit_code", EXIT_INTERNAL))
    except OSError as exc:
        if exc.filename is not None:
            # a file the user named cannot be used (too long a name, no permission, ...)
            eprint(f"cleanplan {args.command}: {exc.filename}: {exc.strerror or exc}")
            return EXIT_USAGE
        if exc.errno in WRITE_ERRNOS:  # a write without a file name: the command's output
            left = BATCH_LEFT if args.command == "batch" else "nothing written"
            eprint(f"cleanplan {args.command}: {cannot_write(_output_named(args), exc, left)}")
            return EXIT_USAGE
        return _internal(args.command, exc, debug)
    except KeyboardInterrupt:
        eprint(f"cleanplan {args.command}: interrupted")
        return 130
    except Terminated:
        return _terminated(args.command)
    except Exception as exc:  # a bug: one line, the traceback with --debug
        if interrupts.interrupted():  # a Ctrl-C that a library turned into its own error
            eprint(f"cleanplan {args.command}: interrupted")
            return 130
        if interrupts.terminated():  # the same of a SIGTERM
            return _terminated(args.command)
        return _internal(args.command, exc, debug)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if previous_int is not None:
            signal.signal(signal.SIGINT, previous_int)


#: What a batch stopped by a write error leaves: its finished jobs and summary.csv, no
#: half-written job folder (``planner.batch.folder.commit``).
BATCH_LEFT = "the jobs finished before are kept, no job is half-written; a rerun resumes"


def _terminated(command: str) -> int:
    """Report a SIGTERM (one line) and give its exit code, 143."""
    eprint(f"cleanplan {command}: terminated")
    return 128 + signal.SIGTERM


class Terminated(BaseException):
    """SIGTERM arrived: raised in the main thread by :func:`_on_sigterm`."""


def _on_sigterm(signum: int, frame: object) -> None:
    """Raise :class:`Terminated` once; a later SIGTERM (a process group's second stop) is
    ignored so that it cannot cut short the cleanup the first one started."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    interrupts.record_terminated()  # if what it raises is swallowed, main still knows
    raise Terminated


def _internal(command: str, exc: BaseException, debug: bool) -> int:
    """Report a bug: one line, the traceback with --debug; exit 1."""
    eprint(
        f"cleanplan {command}: internal error: {type(exc).__name__}: {_one_line(exc)}"
        + ("" if debug else " (run with --debug for the traceback)")
    )
    if debug:
        traceback.print_exception(exc)
    return EXIT_INTERNAL


def _output_named(args: argparse.Namespace) -> str:
    """The output option and path of ``args`` (``-o/--output OUT``, ``--html OUT``), for a
    write that failed without naming its file."""
    for dest, option in (("output", "-o/--output"), ("html", "--html")):
        value = getattr(args, dest, None)
        if isinstance(value, str) and value:
            return f"{option} {value}"
    return "the output"


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())
