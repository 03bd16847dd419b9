"""Progress of many runs: plain lines in a log, each warning once with its count."""

import io

from sumo_pf.study.progress import Progress


def test_log_gets_plain_lines_and_each_warning_once():
    out = io.StringIO()  # not a terminal
    with Progress(4, "tiny", stream=out, interval=0.0) as p:
        for i in range(4):
            p.warn("roundabout: ego e near lane :j_0: the path rounds it by up to 0.7 m")
            p.update(failed=(i == 2))
    text = out.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert lines.count("sumo-pf: warning: roundabout: ego e near lane :j_0: the path rounds it by up to 0.7 m") == 1
    assert any(ln.startswith("sumo-pf: tiny: 4/4 runs done, 1 failed") for ln in lines)
    assert lines[-1].startswith("sumo-pf: the warning above came 4 times")


def test_log_lines_are_rate_limited_but_the_last_is_always_written():
    out = io.StringIO()
    p = Progress(100, "big", stream=out, interval=3600.0)
    for _ in range(100):
        p.update()
    p.close()
    assert [ln.split(",")[0] for ln in out.getvalue().splitlines()] == ["sumo-pf: big: 100/100 runs done"]
