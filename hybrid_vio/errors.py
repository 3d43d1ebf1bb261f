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
