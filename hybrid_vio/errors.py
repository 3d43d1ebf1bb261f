"""Typed errors of the toolkit (the C++ runtime raises the same classes through its bindings).

Library code raises these; only :func:`hybrid_vio.cli.main.main` turns them into exit codes
(docs/conventions.md). Messages name the file, the field and the value.
"""

from __future__ import annotations


class HvioError(Exception):
    """Base class; ``exit_code`` is what the command line returns for it."""

    exit_code = 5


class InputError(HvioError):
    """Bad input data or arguments: a file, a field, a value."""

    exit_code = 1


class ConfigError(HvioError):
    """A config file with an unknown, missing or ill-typed key."""

    exit_code = 3


class ModelError(HvioError):
    """An ONNX model or checkpoint that breaks its contract."""

    exit_code = 4


class RuntimeFailure(HvioError):
    """The runtime failed: native library missing, solver failure."""

    exit_code = 5


class UsageError(HvioError):
    """A command-line flag whose value is out of range or contradicts another flag (argparse's
    own exit code: the command line is wrong, not the data)."""

    exit_code = 2


class OutputError(HvioError):
    """An output that cannot be written (read-only folder, a path under a regular file, disk
    full) or that is refused (it exists, or it is the command's own input). Names the path and
    the reason."""

    exit_code = 1


def describe_os_error(exc: OSError) -> str:
    """'PATH: REASON' for an OS error: the path(s) the OS names and its reason, no traceback."""
    reason = exc.strerror or str(exc)
    if exc.filename is not None and exc.filename2 is not None:
        return f"{exc.filename} -> {exc.filename2}: {reason}"
    if exc.filename is not None:
        return f"{exc.filename}: {reason}"
    return reason
