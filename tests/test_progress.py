"""The one progress implementation: a bar redrawn in place on a terminal, plain lines in a log,
nothing when quiet; ``Reporter`` as the trainers' ``progress=`` callable."""

from __future__ import annotations

import io

from hybrid_vio.progress import NORMAL, QUIET, VERBOSE, Reporter


def test_plain_lines_without_a_terminal_every_tenth():
    out = io.StringIO()
    r = Reporter(NORMAL, out, tty=False)
    with r.bar("run", total=100, unit="frame") as bar:
        for _ in range(100):
            bar.update(1)
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert 10 <= len(lines) <= 12  # the first, one per tenth, the last
    assert lines[-1].startswith("run") and "100/100 frame 100%" in lines[-1] and "frame/s" in lines[-1]


def test_terminal_bar_redraws_in_place_with_rate_and_eta():
    out = io.StringIO()
    r = Reporter(NORMAL, out, tty=True)
    with r.bar("detect", total=4, unit="keyframe") as bar:
        bar.update(2)
        assert "2/4 keyframe  50%" in bar.line() and "keyframe/s" in bar.line() and "<" in bar.line()
        bar.update(2)
    text = out.getvalue()
    assert text.startswith("\r\x1b[2K") and text.endswith("\n") and "4/4 keyframe 100%" in text


def test_unknown_total_shows_count_and_rate():
    bar = Reporter(QUIET, io.StringIO(), tty=False).bar("convert", None, "msg")
    bar.update(7)
    assert "7 msg" in bar.line() and "%" not in bar.line()


def test_quiet_prints_nothing_but_results():
    out = io.StringIO()
    r = Reporter(QUIET, out, tty=True)
    with r.bar("run", total=3) as bar:
        bar.update(3)
    r.write("stage")
    r.detail("detail")
    assert out.getvalue() == ""


def test_verbose_adds_detail_lines():
    out = io.StringIO()
    Reporter(VERBOSE, out, tty=False).detail("ATE 0.01 m")
    Reporter(NORMAL, out, tty=False).detail("hidden")
    assert out.getvalue() == "ATE 0.01 m\n"


def test_reporter_wraps_an_iterable_as_the_trainers_expect():
    out = io.StringIO()
    r = Reporter(NORMAL, out, tty=False)
    bar = r(range(5), desc="epoch 1/2", leave=False)
    seen = []
    for i in bar:
        seen.append(i)
        bar.set_postfix(loss="0.5")
    assert seen == [0, 1, 2, 3, 4] and bar.n == 5 and "loss=0.5" in bar.line()


def test_from_args_reads_the_flags():
    class A:
        quiet, verbose, no_progress = False, True, False

    assert Reporter.from_args(A()).level == VERBOSE
    A.no_progress = True
    assert Reporter.from_args(A()).level == QUIET


def test_set_up_before_the_first_item_does_not_make_the_rate():
    import time

    bar = Reporter(QUIET, io.StringIO(), tty=False).bar("simulate", total=100, unit="frame")
    time.sleep(0.3)  # building the world: no frame yet
    bar.update(1)
    assert "? frame/s" in bar.line() and "<?" in bar.line()  # one item: no rate, no ETA
    time.sleep(0.05)
    bar.update(9)
    rate = float(bar.line().split(" frame/s")[0].split()[-1])
    assert rate > 9 / 0.3  # counted from the first frame, not from the start of the set-up
