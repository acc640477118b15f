"""The ``linkkb`` command line. Each subcommand is a module in ``linkkb.app.commands`` with ``NAME``,
``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.

Every error linkkb raises on purpose, and every operating-system error (a missing or unreadable
file, a full disk), ends as one line ``error: ...`` on stderr and exit code 2; Ctrl-C / SIGTERM end
with what was undone and 128 + the signal number; a closed pipe (``| head``) ends quietly.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings

from linkkb.ontology import LinkKBError

from linkkb.app.commands import COMMANDS


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser; when ``argv`` starts with a command's name, with that command alone (a command
    line never needs the others, and importing every command module costs a fifth of a second)."""
    parser = argparse.ArgumentParser(prog="linkkb", description="A probabilistic knowledge base of "
                                     "instance-level n-ary knowledge for robots.")
    from linkkb import __version__

    parser.add_argument("--version", action="version", version=f"linkkb {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    first = next(iter(argv), None) if argv else None
    named = [m for m in COMMANDS if m.rstrip("_") == first]
    for name in named or COMMANDS:
        mod = importlib.import_module(f"linkkb.app.commands.{name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        _add_output_options(p)
        p.set_defaults(command_run=mod.run)
    return parser


def _add_output_options(p: argparse.ArgumentParser) -> None:
    """``-v`` / ``--quiet`` on every command (a command that has its own keeps it)."""
    for flags, kw in ((("-v", "--verbose"), {"action": "count", "default": 0, "help": "say more on stderr: "
                                               "each HTTP request and linkkb's log (-vv: debug)"}),
                      (("-q", "--quiet"), {"action": "store_true",
                                           "help": "only errors on stderr: no notes, progress bars or warnings"})):
        try:
            p.add_argument(*flags, **kw)
        except argparse.ArgumentError:
            pass


def _verbosity(args: argparse.Namespace) -> int:
    if getattr(args, "quiet", False):
        return 0
    verbose = getattr(args, "verbose", 0)
    return 1 + (int(verbose) if not isinstance(verbose, bool) else int(verbose))


def main(argv: list[str] | None = None) -> int:
    from linkkb.sparql import guard as sparql_guard
    mark = len(sparql_guard.ABANDONED)
    code = _main(argv)
    if sparql_guard.running_since(mark):    # this command abandoned a query it cannot cancel: end the process
        sys.stderr.flush()
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        os._exit(code)
    return code


def _main(argv: list[str] | None) -> int:
    parser = build_parser(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    if not getattr(args, "command_run", None):
        parser.print_help()
        return 0
    from linkkb.store.folder import set_command

    set_command(f"linkkb {args.command}")        # named in the lock file, for those who wait
    warnings.simplefilter("default")
    warnings.formatwarning = lambda msg, cat, *a, **k: f"warning: {msg}\n"
    from .commands.common import set_verbosity

    set_verbosity(_verbosity(args))
    from linkkb.store.interrupts import Cancelled

    try:
        code = int(args.command_run(args) or 0)
        sys.stdout.flush()                  # a closed pipe shows here, not in the interpreter's exit
        return code
    except LinkKBError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        _quiet_stdout()
        return 141                          # as a shell reports a SIGPIPE
    except OSError as e:
        where = f": {e.filename}" if getattr(e, "filename", None) else ""
        print(f"error: {e.strerror or e}{where}", file=sys.stderr)
        return 2
    except Cancelled as e:
        print(f"cancelled{_undone(args)} ({e})", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"cancelled{_undone(args)}", file=sys.stderr)
        return 130


def _undone(args: argparse.Namespace) -> str:
    return ", nothing imported" if getattr(args, "command", "") == "import" else ""


def _quiet_stdout() -> None:
    """After a closed pipe, point stdout at /dev/null so the interpreter's final flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
