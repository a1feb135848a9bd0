"""Progress of long work (issue 19): quiet for short work, a line now and then in a log, one
line redrawn on a terminal, silent with NONHOLO_PROGRESS=0."""

from __future__ import annotations

import io
import time

from nonholo_envs._progress import progress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _slow(n: int, stream, **kwargs) -> list[int]:
    out = []
    for i in progress(range(n), n, "compare lean", stream=stream, **kwargs):
        time.sleep(0.01)
        out.append(i)
    return out


def test_short_work_says_nothing():
    log = io.StringIO()
    assert _slow(5, log) == list(range(5)) and log.getvalue() == ""


def test_a_log_gets_lines_and_a_last_one():
    log = io.StringIO()
    assert _slow(20, log, after=0.0, every=0.05) == list(range(20))
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("compare lean: 1/20 episodes")
    assert lines[-1].startswith("compare lean: 20/20 episodes") and "left" not in lines[-1]
    assert 2 <= len(lines) <= 21


def test_a_terminal_gets_one_line_redrawn(monkeypatch):
    tty = _Tty()
    _slow(10, tty, after=0.0)
    text = tty.getvalue()
    assert text.count("\n") == 1 and "\r" in text and "10/10 episodes" in text
    monkeypatch.setenv("NONHOLO_PROGRESS", "0")
    quiet = io.StringIO()
    _slow(10, quiet, after=0.0, every=0.0)
    assert quiet.getvalue() == ""
