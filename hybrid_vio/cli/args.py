"""Flag value types and checks shared by the commands: a bad value is a bad command line.

argparse turns an ``ArgumentTypeError`` into ``hvio CMD: error: argument --flag: MESSAGE`` and
exit code 2, so every message here says the value and the range it missed. Checks that need
two flags at once (an output that is its own input) raise :class:`UsageError` (also 2).
"""

from __future__ import annotations

import argparse
import math
import os

from hybrid_vio.errors import UsageError


def _number(text: str, kind, what: str):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not {what}") from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number")
    return value


def float_in(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False, unit: str = ""):
    """A finite float within [lo, hi] (``lo_open``: lo itself excluded)."""

    def parse(text: str) -> float:
        v = _number(text, float, "a number")
        low_bad = lo is not None and (v <= lo if lo_open else v < lo)
        if low_bad or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{text}{unit} is outside {_range(lo, hi, lo_open)}")
        return v

    parse.__name__ = "number"
    return parse


def int_in(lo: int | None = None, hi: int | None = None):
    def parse(text: str) -> int:
        v = _number(text, int, "an integer")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{text} is outside {_range(lo, hi, False)}")
        return v

    parse.__name__ = "integer"
    return parse


def _range(lo, hi, lo_open: bool) -> str:
    def fmt(x) -> str:
        return str(x) if isinstance(x, int) else f"{x:g}"

    if hi is None:
        return f"{'>' if lo_open else '>='} {fmt(lo)}" if lo is not None else "the allowed range"
    if lo is None:
        return f"<= {fmt(hi)}"
    return f"{'(' if lo_open else '['}{fmt(lo)}, {fmt(hi)}]"


def finite_float(text: str) -> float:
    return _number(text, float, "a number")


def path_arg(text: str) -> str:
    """A path: not empty, no NUL byte (the OS would refuse it with an unclear message later)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("empty path")
    if "\0" in text:
        raise argparse.ArgumentTypeError(f"{text!r} contains a NUL byte")
    return text


def refuse_own_input(out_flag: str, out: str | os.PathLike | None, inputs: dict[str, object]) -> None:
    """An output that is one of the command's inputs, or a folder holding one, would destroy
    what it reads: refuse it, naming both flags and the path."""
    from hybrid_vio.io.atomic import clobbers

    if out is None:
        return
    for flag, value in inputs.items():
        for path in value if isinstance(value, (list, tuple)) else [value]:
            if path is not None and clobbers(out, path):
                raise UsageError(
                    f"{out_flag} {out} is the input {flag} {path} (or a folder holding it): "
                    "an output must not overwrite what the command reads"
                )
