"""Progress into a log (stderr not a terminal): plain lines every ~10 s, where a tqdm bar prints nothing."""

from __future__ import annotations

import io

import pytest

from rbsl_lab.cli.common import PlainProgress, cycle_bar, progress


def test_plain_progress_says_what_how_far_and_how_long_left() -> None:
    now = [100.0]
    out = io.StringIO()
    bar = PlainProgress(160, "tour", "episodes", every=10.0, stream=out, clock=lambda: now[0])
    for _ in range(40):  # 40 episodes in 40 s: a line at 10, 20, 30 and 40 s, none between
        now[0] += 1.0
        bar.update()
    now[0] += 120.0
    bar.set(160)
    lines = out.getvalue().splitlines()
    assert lines[0] == "rbsl-lab: tour: started, 160 episodes to go"
    assert lines[1] == "rbsl-lab: tour: 10/160 episodes (6%), 0:10 elapsed, about 2:30 left"
    assert lines[4] == "rbsl-lab: tour: 40/160 episodes (25%), 0:40 elapsed, about 2:00 left"
    assert lines[5] == "rbsl-lab: tour: 160/160 episodes (100%), done in 2:40"
    assert len(lines) == 6


def test_the_demos_bars_print_plain_lines_when_stderr_is_a_log(capsys: pytest.CaptureFixture[str]) -> None:
    with progress(3, "tour", "episodes") as update:  # under pytest, stderr is not a terminal
        for _ in range(3):
            update()
    with cycle_bar(4, "training rbsl", plain_every=10.0) as on_cycle:
        for cycle in range(1, 5):
            on_cycle(cycle, {})
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "rbsl-lab: tour: started, 3 episodes to go"
    assert err[1].startswith("rbsl-lab: tour: 3/3 episodes (100%), done in ")
    assert err[2] == "rbsl-lab: training rbsl: started, 4 cycles to go"
    assert err[3].startswith("rbsl-lab: training rbsl: 4/4 cycles (100%), done in ")
    assert len(err) == 4
