"""Progress of long commands: one implementation for every command that has a loop to report on.

On a terminal a bar is redrawn in place (count, rate, ETA) at most a few times a second; when
stderr is not a terminal (CI logs, pipes) plain lines are written instead, one every tenth of
the work or every ``PLAIN_EVERY_S`` seconds, so a log stays short and still shows life.
``--quiet`` silences bars and stage lines (errors and the command's result still print);
``--verbose`` adds detail lines. Everything goes to stderr: stdout stays the command's result.

    reporter = Reporter.from_args(args)
    for frame in reporter.iterate(frames, "render", unit="frame"):
        ...
    with reporter.bar("run", total=n_frames, unit="frame") as bar:
        bar.update(1)

A :class:`Reporter` is also a callable ``reporter(iterable, desc=..., total=..., leave=...)``
that returns a bar, the interface the trainers take (``progress=``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import IO

QUIET, NORMAL, VERBOSE = 0, 1, 2
TTY_REDRAW_S = 0.2  # a bar redrawn faster than this only costs terminal time
PLAIN_EVERY_S = 10.0  # without a terminal: a line at least this often while work goes on


def add_progress_args(p) -> None:
    """--quiet / --verbose on a command's parser (mutually exclusive)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bars or stage lines (errors still print)")
    g.add_argument("-v", "--verbose", action="store_true", help="more detail while the command runs")


def _format_duration(s: float) -> str:
    if s != s or s < 0 or s == float("inf"):  # NaN, negative, unknown
        return "?"
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60:02d}:{s % 60:02d}"


def _format_rate(r: float) -> str:
    return "?" if r != r else f"{r:.1f}"


@dataclass
class Reporter:
    """Where progress goes and how much of it; ``tty`` None: asks the stream."""

    level: int = NORMAL
    stream: IO[str] | None = None
    tty: bool | None = None

    @staticmethod
    def from_args(args) -> Reporter:
        quiet = getattr(args, "quiet", False) or getattr(args, "no_progress", False)
        return Reporter(QUIET if quiet else VERBOSE if getattr(args, "verbose", False) else NORMAL)

    @property
    def out(self) -> IO[str]:
        return self.stream if self.stream is not None else sys.stderr

    @property
    def is_tty(self) -> bool:
        if self.tty is not None:
            return self.tty
        isatty = getattr(self.out, "isatty", None)
        return bool(isatty and isatty())

    def write(self, message: str) -> None:
        """A stage line (not when quiet)."""
        if self.level >= NORMAL:
            print(message, file=self.out, flush=True)

    def log(self, message: str) -> None:
        """A result line on stdout, printed even when quiet; on a terminal the bar's line is
        cleared first so the two do not run into each other (the bar redraws on its next update)."""
        if self.is_tty and self.level >= NORMAL:
            print("\r\x1b[2K", end="", file=self.out, flush=True)
        print(message, flush=True)

    def detail(self, message: str) -> None:
        """A line shown with --verbose only."""
        if self.level >= VERBOSE:
            print(message, file=self.out, flush=True)

    def bar(self, label: str, total: int | None = None, unit: str = "it", leave: bool = True) -> Bar:
        return Bar(self, label, total, unit, leave)

    def iterate(self, items: Iterable, label: str, total: int | None = None, unit: str = "it") -> Iterator:
        if total is None and hasattr(items, "__len__"):
            total = len(items)
        with self.bar(label, total, unit) as b:
            for item in items:
                yield item
                b.update(1)

    def __call__(self, iterable: Iterable, desc: str = "", total: int | None = None, leave: bool = True) -> Bar:
        """The trainers' interface: a bar that iterates ``iterable``."""
        if total is None and hasattr(iterable, "__len__"):
            total = len(iterable)
        return Bar(self, desc, total, "it", leave, iterable)


class Bar:
    """A count towards ``total`` (None: unknown) with rate and ETA; see the module text."""

    def __init__(
        self, reporter: Reporter, label: str, total: int | None, unit: str, leave: bool = True, iterable: Iterable | None = None
    ) -> None:
        self.reporter, self.label, self.total, self.unit, self.leave = reporter, label, total, unit, leave
        self.n = 0
        self.postfix = ""
        self._iterable = iterable
        self._t0 = time.monotonic()
        self._last_draw = -1e9
        self._last_plain_n = 0
        self._first: tuple[float, int] | None = None  # (time, count) of the first update: the rate starts there
        self._closed = False
        self._tty = reporter.is_tty

    def __enter__(self) -> Bar:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __iter__(self) -> Iterator:
        try:
            for item in self._iterable if self._iterable is not None else ():
                yield item
                self.update(1)
        finally:
            self.close()

    def set_postfix(self, **values) -> None:
        self.postfix = " ".join(f"{k}={v}" for k, v in values.items())

    def update(self, n: int = 1) -> None:
        self.n += n
        self._mark_first()
        self._maybe_draw(final=False)

    def set(self, n: int) -> None:
        """Sets the count (for watchers that read progress from elsewhere)."""
        self.n = max(self.n, n)
        self._mark_first()
        self._maybe_draw(final=False)

    def _mark_first(self) -> None:
        if self._first is None and self.n > 0:  # the set-up before the first item is not the loop's rate
            self._first = (time.monotonic(), self.n)

    def rate(self) -> float:
        """Items per second since the first update; NaN (shown '?') until a second one."""
        now = time.monotonic()
        if self._first is None:
            return 0.0
        t, n = self._first
        return (self.n - n) / (now - t) if self.n > n and now > t else float("nan")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._maybe_draw(final=True)

    def line(self) -> str:
        """`label  n/total unit  pct  rate  elapsed<eta  postfix` (the total parts when known)."""
        elapsed = time.monotonic() - self._t0
        rate = self.rate()
        parts = [self.label]
        if self.total:
            frac = min(1.0, self.n / self.total)
            width = 20
            filled = int(round(frac * width))
            parts.append(f"[{'#' * filled}{'.' * (width - filled)}] {self.n}/{self.total} {self.unit} {100 * frac:3.0f}%")
            eta = (self.total - self.n) / rate if rate > 0 else float("nan")
            parts.append(f"{_format_rate(rate)} {self.unit}/s {_format_duration(elapsed)}<{_format_duration(eta)}")
        else:
            parts.append(f"{self.n} {self.unit} {_format_rate(rate)} {self.unit}/s {_format_duration(elapsed)}")
        if self.postfix:
            parts.append(self.postfix)
        return "  ".join(parts)

    def _maybe_draw(self, final: bool) -> None:
        r = self.reporter
        if r.level < NORMAL:
            return
        now = time.monotonic()
        if self._tty:
            if final or now - self._last_draw >= TTY_REDRAW_S:
                self._last_draw = now
                end = "\n" if final and self.leave else ""
                text = self.line() if not (final and not self.leave) else ""
                print(f"\r\x1b[2K{text}", end=end, file=r.out, flush=True)
            return
        step = max(1, (self.total or 0) // 10)
        due = now - self._last_draw >= PLAIN_EVERY_S or (self.total and self.n - self._last_plain_n >= step)
        if (final and self.leave and self.n != self._last_plain_n) or (not final and due):
            self._last_draw, self._last_plain_n = now, self.n
            print(self.line(), file=r.out, flush=True)
