"""Checked conversion of the values a reader parses (YAML fields, CSV cells, file text).

Each helper turns a value into what the reader needs or raises InputError naming the file,
the field and the value: a bare ValueError/TypeError from float() or int() says none of
those, and a NaN that float() accepts would travel on into the estimator.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from hybrid_vio.errors import InputError

INT64_MAX = 2**63 - 1


def read_text(path: Path, what: str) -> str:
    """A UTF-8 text file; unreadable or not UTF-8 is an InputError."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{path}: cannot read {what} ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: {what} is not UTF-8 text (byte {exc.start}: {exc.object[exc.start : exc.start + 1]!r})") from None


def _finite(v: float) -> bool:
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond any float
        return False


def number(value, where: str, field: str, integer: bool = False, minimum: float | None = None) -> float | int:
    """A finite number (YAML int/float or a numeric string); ``integer``: an integral one."""
    v = value
    if isinstance(v, str):
        try:
            v = int(v) if integer else float(v)
        except ValueError:
            pass
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
        kind = "an integer" if integer else "a finite number"
        raise InputError(f"{where}: field '{field}' has value {value!r}, expected {kind}")
    if integer:
        if v != int(v) or abs(int(v)) > INT64_MAX:
            raise InputError(f"{where}: field '{field}' has value {value!r}, expected an integer")
        v = int(v)
    else:
        v = float(v)  # YAML's 200 and 200.0 give the same value and the same type
    if minimum is not None and v < minimum:
        raise InputError(f"{where}: field '{field}' has value {value!r}, expected at least {minimum:g}")
    return v


def numbers(value, where: str, field: str, n: int | None = None, integer: bool = False) -> list:
    """A list of finite numbers (``n`` of them where given)."""
    if not isinstance(value, (list, tuple)) or (n is not None and len(value) != n):
        want = f"a list of {n} numbers" if n is not None else "a list of numbers"
        raise InputError(f"{where}: field '{field}' has value {value!r}, expected {want}")
    return [number(v, where, f"{field}[{k}]", integer) for k, v in enumerate(value)]


def matrix4(value, where: str, field: str) -> np.ndarray:
    """A 4x4 matrix of finite numbers, as 4 rows of 4 or 16 numbers in row-major order."""
    rows = value if isinstance(value, (list, tuple)) else None
    if rows is not None and len(rows) == 4 and all(isinstance(r, (list, tuple)) for r in rows):
        rows = [v for r in rows for v in (r if len(r) == 4 else [None] * 5)]  # a short row: no match
    if rows is None or len(rows) != 16:
        raise InputError(f"{where}: field '{field}' is not a 4x4 matrix ({value!r})")
    return np.array(numbers(rows, where, field, 16), dtype=np.float64).reshape(4, 4)


@contextmanager
def naming(path: Path):
    """Prefixes the file's name to an InputError raised without it (the rig models' own checks
    know the camera or the IMU, not the file the values came from)."""
    try:
        yield
    except InputError as exc:
        if str(path) in str(exc):
            raise
        raise InputError(f"{path}: {exc}") from None
