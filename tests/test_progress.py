"""Progress of long runs (issue 11, group 3): tqdm on a terminal, plain log
lines otherwise, nothing for short runs or when disabled."""

import io

from lqverify.progress import Progress


class TTY(io.StringIO):
    def isatty(self):
        return True


ROW = {"cost": 1.25, "grad_mapping_sq": 3e-4}


def test_log_lines_when_not_a_terminal():
    s = io.StringIO()
    p = Progress("gda/gn", 100, stream=s, delay=0.0, log_interval=0.0)
    for t in range(3):
        p(t, ROW)
    p.close()
    lines = s.getvalue().splitlines()
    assert "\r" not in s.getvalue()
    assert lines[0].startswith("gda/gn: t=0/100 cost=1.25 |G|^2=3.00e-04")
    assert len(lines) == 4 and lines[-1].startswith("gda/gn: done after 2 iterations")


def test_short_runs_and_disabled_show_nothing():
    s = io.StringIO()
    p = Progress("x", 10, stream=s)  # default delay 2 s: a fast run stays silent
    for t in range(50):
        p(t, ROW)
    p.close()
    assert s.getvalue() == ""
    s2 = io.StringIO()
    q = Progress("x", 10, stream=s2, enabled=False, delay=0.0, log_interval=0.0)
    q(0, ROW)
    q.close()
    assert s2.getvalue() == ""


def test_tqdm_on_a_terminal():
    s = TTY()
    p = Progress("nested/gn", 5000, stream=s, delay=0.0)
    for t in range(5):
        p(t, ROW)
    p.close()
    out = s.getvalue()
    assert "nested/gn" in out and "cost=1.25" in out and "\r" in out
    assert "5000" not in out  # no bar scaled to the iteration cap
