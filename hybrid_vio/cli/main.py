"""``hvio``: the toolkit's command line.

Each subcommand lives in its own module ``hybrid_vio/cli/<name>_cmd.py`` that exposes
``register(subparsers)`` (and optionally ``ORDER``, its place in --help); modules are found
by name, so adding a command touches no other file. A handler returns an exit code or None. Library code raises typed
errors (:mod:`hybrid_vio.errors`); this function is the one place that maps them to exit
codes and prints them without a traceback (``HVIO_DEBUG=1`` shows it). An OS error that no
layer below turned into a typed one (a read-only folder, a path under a regular file, a full
disk) is reported the same way, as exit 1 with its path and reason. A bad command line (unknown
flag, a value out of range: :mod:`hybrid_vio.cli.args`) returns argparse's 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys
import threading
import traceback

from hybrid_vio import __version__
from hybrid_vio.errors import HvioError, describe_os_error


def _command_modules():
    import hybrid_vio.cli as package

    names = [m.name for m in pkgutil.iter_modules(package.__path__) if m.name.endswith("_cmd")]
    modules = [importlib.import_module(f"hybrid_vio.cli.{n}") for n in names]
    return sorted(modules, key=lambda m: (getattr(m, "ORDER", 100), m.__name__))


DESCRIPTION = """\
hybrid_vio: visual-inertial localisation and census of marine ranches for small AUVs.

Start with `hvio demo` (a short end-to-end run on built-in data), then see each command's
--help. Exit codes: 0 ok, 1 bad input or an output that cannot be written (its path and
the reason), 2 bad command line (a flag, its value), 3 bad config, 4 bad model, 5 runtime
failure.
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hvio", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"hvio {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in _command_modules():
        module.register(sub)
    return parser


def _interrupt_on_sigint() -> None:
    """SIGINT raises KeyboardInterrupt (answered below with 130), as hvio-run installs its own
    handler: a shell starts background jobs with SIGINT ignored and Python keeps an inherited
    SIG_IGN, so `kill -INT` of a backgrounded command would otherwise do nothing."""
    if threading.current_thread() is threading.main_thread():  # only the main thread may set handlers
        signal.signal(signal.SIGINT, signal.default_int_handler)


def main(argv: list[str] | None = None) -> int:
    _interrupt_on_sigint()
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help/--version (0) or a bad command line (2): a code, for in-process callers
        return exc.code if isinstance(exc.code, int) else 2
    try:
        code = args.handler(args)
        return 0 if code is None else int(code)
    except HvioError as exc:
        return _report(args, str(exc), exc.exit_code)
    except OSError as exc:
        return _report(args, describe_os_error(exc), 1)
    except KeyboardInterrupt:
        print(f"hvio {args.command}: interrupted", file=sys.stderr)
        return 130


def _report(args, message: str, code: int) -> int:
    if os.environ.get("HVIO_DEBUG"):
        traceback.print_exc()
    print(f"hvio {args.command}: error: {message}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
