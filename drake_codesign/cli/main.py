"""Argument parsing and error handling for the ``drake-codesign`` console script.

Each command lives in its own module ``drake_codesign.cli.<command>`` with a
``run(args: argparse.Namespace) -> int`` function, imported only when used (so
``drake-codesign missions`` does not pay for importing Drake).

Exit codes (README, docs/DESIGN.md): 0 done; 1 ``check`` found the spec VIOLATED or
``verify`` rejects the certificate; 2 bad input, one line ``error: <file>:<where>:
<what>`` (argparse errors add the usage line first); 3 no solution at the asked margin
or synthesis failed; 4 the guarantee chain does not hold on the flight; 130 interrupted
(Ctrl-C). 3 and 4 are raised after the outputs are written.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import signal
import sys
from collections.abc import Sequence

from drake_codesign import __version__
from drake_codesign.errors import ChainFailedError, InputError, NoSolutionError

EXIT_OK = 0
EXIT_VIOLATED = 1
EXIT_BAD_INPUT = 2
EXIT_NO_SOLUTION = 3
EXIT_CHAIN_FAILED = 4


class _UsageError(InputError):
    """An argparse error: printed after the usage line of the (sub)command."""

    def __init__(self, usage: str, prog: str, message: str):
        self.usage = usage.strip()
        super().__init__(prog, "", message)


class _OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are the usage line, one error line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(self.format_usage(), self.prog, message)


def _quiet_flag(parser: argparse.ArgumentParser) -> None:
    """``-q/--quiet``, accepted before or after the command (SUPPRESS keeps the other's)."""
    parser.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=argparse.SUPPRESS,
        help="no progress messages on stderr",
    )


def _planner_cluster_flags(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` / ``--scheduler ADDRESS``: the planner's starts screened on Dask."""
    cluster = parser.add_mutually_exclusive_group()
    cluster.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="screen the planner's starts on N local Dask workers (default: serially)",
    )
    cluster.add_argument(
        "--scheduler", metavar="ADDRESS", help="screen them on a Dask scheduler, tcp://host:port"
    )


def build_parser() -> argparse.ArgumentParser:
    """Returns the parser for every command of DESIGN.md (plus documented extensions)."""
    parser = _OneLineParser(
        prog="drake-codesign",
        description="Provably flyable multi-UAV trajectories from STL missions.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    _quiet_flag(parser)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_OneLineParser)
    commands.required = True

    run = commands.add_parser("run", help="synthesize/load, plan, simulate, check and replay")
    run.add_argument("mission", help="mission YAML path or built-in mission name")
    run.add_argument("--controller", metavar="CERT", help="certificate JSON path or shipped name")
    run.add_argument(
        "--synthesize", action="store_true", help="synthesize the controller instead of loading"
    )
    run.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output folder, replaced as a whole (default: runs/MISSION)",
    )
    run.add_argument("--no-html", action="store_true", help="skip the Meshcat replay.html")
    run.add_argument(
        "--wind", type=float, default=0.0, metavar="W", help="max wind per axis, m/s^2 (default 0)"
    )
    run.add_argument("--seed", type=int, default=0, metavar="S", help="wind seed (default 0)")
    _planner_cluster_flags(run)

    synthesize = commands.add_parser("synthesize", help="SOS synthesis of the tracking controller")
    synthesize.add_argument("--config", metavar="FILE", help="synthesis settings (YAML)")
    synthesize.add_argument(
        "--out", metavar="CERT", default="certificate.json", help="certificate path to write"
    )

    verify = commands.add_parser("verify", help="independent re-check of a certificate")
    verify.add_argument(
        "certificate", metavar="CERT", help="controller certificate JSON path or shipped name"
    )

    plan = commands.add_parser("plan", help="plan trajectories with a robustness margin")
    plan.add_argument("mission", help="mission YAML path or built-in mission name")
    margin = plan.add_mutually_exclusive_group()
    margin.add_argument(
        "--controller",
        metavar="CERT",
        help="take the margin from this certificate (path or shipped name; default: the "
        "mission's default certificate)",
    )
    margin.add_argument(
        "--delta", type=float, metavar="D", help="position error bound, m (0: no margin)"
    )
    plan.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output folder, replaced as a whole (default: runs/MISSION-plan)",
    )
    _planner_cluster_flags(plan)

    check = commands.add_parser("check", help="robustness of a spec on a recorded trace")
    check.add_argument("--mission", required=True, help="mission YAML path or built-in name")
    check.add_argument("--trace", required=True, metavar="TRACE", help="trace CSV")
    check.add_argument("--spec", metavar="TEXT", help="spec to check instead of the mission's")
    check.add_argument("--json", action="store_true", help="print the result as JSON")

    commands.add_parser("missions", help="list the built-in missions")
    commands.add_parser("certificates", help="list the shipped controller certificates")

    campaign = commands.add_parser("campaign", help="many flights on Dask: Monte Carlo, sweeps")
    campaign.add_argument("file", metavar="FILE", help="campaign YAML (docs/DESIGN.md)")
    cluster = campaign.add_mutually_exclusive_group()
    cluster.add_argument("--workers", type=int, metavar="N", help="local workers (default: cores)")
    cluster.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, tcp://host:port")
    campaign.add_argument("--out", metavar="DIR", help="output folder (default: campaigns/NAME)")
    campaign.add_argument("--resume", action="store_true", help="continue the campaign in DIR")
    for subparser in commands.choices.values():
        _quiet_flag(subparser)
    return parser


def configure_logging(quiet: bool) -> None:
    """Progress messages (INFO) to stderr, or with ``quiet`` warnings and errors only.

    The level sits on the stderr handler as well as on the root logger: pydrake sets its
    own ``drake`` logger to INFO when it is imported (after this call), and a logger with
    its own level hands its records to the root's handlers whatever the root's level, so
    only the handler's level and filter keep Drake's messages off stderr. Drake's own
    INFO messages (e.g. "Meshcat listening for connections at http://localhost:...", for
    a server that is gone when the command ends) are never shown; its warnings are.
    """
    level = logging.WARNING if quiet else logging.INFO
    handler = logging.StreamHandler(sys.stderr)
    handler.setLevel(level)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler.addFilter(_no_drake_info)
    handler.set_name(_HANDLER_NAME)
    root = logging.getLogger()
    # Replace only the handler an earlier call installed (main() may run many times in one
    # process): handlers of the host (a notebook's, pytest's caplog) stay attached.
    for old in [h for h in root.handlers if h.get_name() == _HANDLER_NAME]:
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level)


_HANDLER_NAME = "drake-codesign-stderr"


def _no_drake_info(record: logging.LogRecord) -> bool:
    """False for records below WARNING from pydrake's ``drake`` logger."""
    from_drake = record.name == "drake" or record.name.startswith("drake.")
    return not (from_drake and record.levelno < logging.WARNING)


_PATH_ARGUMENTS = {
    "mission": "MISSION",
    "certificate": "CERT",
    "file": "FILE",
    "out": "--out",
    "controller": "--controller",
    "config": "--config",
    "trace": "--trace",
    "scheduler": "--scheduler",
}
"""Arguments naming a file, folder, certificate or address (dest -> as the user typed it)."""


def _refuse_empty(args: argparse.Namespace) -> None:
    """Raises InputError for an empty file, folder or name argument (``--out ""`` would
    otherwise mean the default folder, ``verify ""`` the current folder)."""
    for dest, option in _PATH_ARGUMENTS.items():
        if getattr(args, dest, None) == "":
            raise InputError(option, "", "empty, expected a path or a name")


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line ``argv`` (None: sys.argv) and returns its exit code (the console
    script enters through :func:`console`)."""
    try:
        args = build_parser().parse_args(argv)
        args.quiet = getattr(args, "quiet", False)
        _refuse_empty(args)
        configure_logging(quiet=args.quiet)
        command = importlib.import_module(f"drake_codesign.cli.{args.command}")
        code = command.run(args)
    except _UsageError as error:
        print(error.usage, file=sys.stderr)
        print(f"error: {error}", file=sys.stderr)
        code = EXIT_BAD_INPUT
    except InputError as error:
        print(f"error: {error}", file=sys.stderr)
        if error.context:
            print(error.context, file=sys.stderr)
        code = EXIT_BAD_INPUT
    except NoSolutionError as error:
        print(f"error: {error}", file=sys.stderr)
        code = EXIT_NO_SOLUTION
    except ChainFailedError as error:
        print(f"error: {error}", file=sys.stderr)
        code = EXIT_CHAIN_FAILED
    except KeyboardInterrupt:
        code = _handled_interrupt()
    except Exception as error:
        if not _interrupted(error):
            raise
        code = _handled_interrupt()
    return code


def _handled_interrupt() -> int:
    """Prints the interrupted line and returns 130, the exit code of a Ctrl-C.

    A Ctrl-C inside code run from text through ``PyRun_String`` (Python's ``exec`` and
    ``eval`` of a string, as ``namedtuple`` and ``dataclasses`` build their methods, and
    pybind11's ``py::eval``, 14 calls while pydrake imports: counted with gdb) sets
    CPython's "unhandled KeyboardInterrupt" flag even when the exception is caught here;
    ``python -m`` then ended the process by SIGINT (return code -2) instead of this 130.
    Running an empty statement through the same C API clears the flag (CPython resets it
    before each such run).
    """
    print("error: interrupted", file=sys.stderr)
    if sys.implementation.name == "cpython":
        import ctypes

        ctypes.pythonapi.PyRun_SimpleString(b"pass")
    return 130


def _interrupted(error: BaseException) -> bool:
    """True for an exception a Ctrl-C turned into another: an import cut short ("ImportError:
    initialization failed", caused by the KeyboardInterrupt) or a Python callback of Drake's
    (SNOPT's cost) whose KeyboardInterrupt pydrake re-raises as a RuntimeError naming it."""
    seen: set[int] = set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        if isinstance(error, KeyboardInterrupt):
            return True
        if isinstance(error, RuntimeError) and str(error).count("KeyboardInterrupt"):
            return True
        error = error.__cause__ or error.__context__
    return False


def console(argv: Sequence[str] | None = None) -> int:
    """The console script's entry point (and ``python -m``'s): :func:`main`, then Ctrl-C ignored.

    Once :func:`main` has returned, the command's work is done (its outputs written) and its
    exit code decided. The interpreter's teardown after it (pydrake's and numba's modules
    take a noticeable time) runs with SIGINT's default action restored, so a Ctrl-C then
    killed the process by SIGINT (return code -2) instead of exiting with that code.
    """
    code = main(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code


if __name__ == "__main__":
    sys.exit(console())
