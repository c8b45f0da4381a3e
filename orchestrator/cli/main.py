"""The ``awe-cosim`` command line: a thin front over library functions.

Each sub-command lives in a module with a ``register(subparsers)`` function that adds
its parser (:func:`orchestrator.cli.core.add_command`: a description and examples in its
``--help``, and the global options of :func:`orchestrator.cli.core.add_global_options`)
and sets ``func``; a new module is added to :data:`COMMAND_MODULES`. This module only
wires them up, sets up logging (:func:`orchestrator.cli.logs.configure_logging`: stderr,
``--quiet``, ``--log-file``, each warning once) and turns
:class:`~orchestrator.errors.UserError` into a one-line message and its exit code (2 bad
input, 3 a run that failed: :mod:`orchestrator.errors`); Ctrl-C exits with 130.
"""

from __future__ import annotations

import argparse
import logging
import shlex
import sys
from collections.abc import Sequence

from orchestrator import __version__
from orchestrator.cli.core import add_global_options
from orchestrator.cli.logs import configure_logging, reset_logging, to_log_file
from orchestrator.errors import UserError

log = logging.getLogger(__name__)

# Modules that contribute sub-commands (each has register(subparsers)).
COMMAND_MODULES = (
    "orchestrator.cli.core",
    "orchestrator.cli.kite",
    "orchestrator.cli.platform",
    "orchestrator.cli.studies",
    "orchestrator.cli.convergence",
    "orchestrator.cli.fmus",
    "orchestrator.cli.export",
    "orchestrator.cli.compare",
    "orchestrator.cli.plot",
    "orchestrator.cli.report",
)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every registered sub-command."""
    import importlib

    parser = argparse.ArgumentParser(
        prog="awe-cosim",
        description="Co-simulation of a pumping AWE kite on a moored spar buoy. "
        "`awe-cosim COMMAND --help` describes each command with examples.",
        epilog="examples:\n"
        "  awe-cosim run scenarios/onshore_L900.yaml --out runs/onshore_L900\n"
        "  awe-cosim --quiet --log-file run.log run scenarios/onshore_L900.yaml --out runs/q\n"
        "  awe-cosim validate scenarios/wave_a_L900.yaml --set kite.tether_length_m=1100\n"
        "  awe-cosim report runs/onshore_L900\n"
        "  awe-cosim params kite\n\n"
        "The global options may also follow the command's name.\n"
        "exit codes: 0 done, 2 bad input, 3 a run (or a case) failed, 130 interrupted "
        "(143 for SIGTERM)\n",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    add_global_options(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The ``awe-cosim`` command (``argv``: its arguments, default ``sys.argv[1:]``);
    returns the exit code (the console script is :func:`console`)."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = ["awe-cosim", *map(str, argv)]  # the command line (a run's provenance)
    if args.quiet and hasattr(args, "no_progress"):
        args.no_progress = True
    from orchestrator.runs.outdir import release_held

    try:
        configure_logging(verbose=args.verbose, quiet=args.quiet, log_file=args.log_file)
        to_log_file(logging.INFO, "command: " + shlex.join(args.argv))
        code = int(args.func(args) or 0)
        to_log_file(logging.INFO, f"exit code {code}")
        return code
    except UserError as exc:
        for line in str(exc).split("\n"):  # (not splitlines: a key may hold U+0085)
            print(f"error: {line}", file=sys.stderr)
        to_log_file(logging.ERROR, f"{exc} (exit code {exc.exit_code})")
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        to_log_file(logging.ERROR, "interrupted")
        return 130
    except RecursionError:
        print("error: input nested too deeply", file=sys.stderr)
        return 2
    finally:
        release_held()
        reset_logging()


#: Exit code of a command whose output's reader closed the pipe: 128 + SIGPIPE, as the
#: shell reports a command that the signal ended.
BROKEN_PIPE_EXIT = 141


def console() -> None:
    """The ``awe-cosim`` console script: :func:`main`, then exit with its code (a reader
    that closes the output pipe early ends the command quietly, exit code
    :data:`BROKEN_PIPE_EXIT`, whatever the command).

    The objects alive at the exit are first moved out of the garbage collector's reach
    (:func:`gc.freeze`): the interpreter's last collections would otherwise walk every
    object of numpy, scipy, numba and matplotlib, about 0.3 s at the end of every
    command. The exit is otherwise the usual one (atexit handlers, files, logging)."""
    import gc

    try:
        code = main()
        sys.stdout.flush()  # (a closed reader shows here, not at the interpreter's exit)
    except BrokenPipeError:
        # the reader of the output went away (``awe-cosim params | head``): stop quietly,
        # as a command killed by SIGPIPE; what is left to print goes nowhere
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        code = BROKEN_PIPE_EXIT
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    console()
