"""The stderr progress reporter: plain lines off a terminal (with heartbeats), a live line on
one, nothing when quiet; the commands that run long report through it."""

from __future__ import annotations

import io
import time

import pytest
from click.testing import CliRunner
from rich.console import Console

from crf_compiler.cli import cli as crf_main
from crf_compiler.progress import Reporter


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def plain(**kw) -> tuple[Reporter, io.StringIO]:
    out = io.StringIO()
    console = Console(file=out, force_terminal=False, width=200)
    return Reporter("crf plan", console=console, heartbeat_s=0, **kw), out


def test_plain_lines_name_stage_detail_and_elapsed():
    clock = Clock()
    rep, out = plain(clock=clock)
    with rep:
        rep("grounding", "llm(openai)")
        clock.t += 2.5
        rep("generate", "round 1, asking openai")
        clock.t += 61
        rep("retry", "attempt 2 of 4 in 1.0 s after: HTTP 429")
    lines = out.getvalue().splitlines()
    assert lines == [
        "crf plan: [    0.0 s] grounding: llm(openai)",
        "crf plan: [    2.5 s] generate: round 1, asking openai",
        "crf plan: [1 min 03.5 s] generate: attempt 2 of 4 in 1.0 s after: HTTP 429",
    ]
    assert [e[1] for e in rep.events] == ["grounding", "generate", "retry"]


def test_quiet_prints_nothing():
    rep, out = plain(quiet=True)
    with rep:
        rep("planning", "attempt 1")
        rep.note("stopped")
    assert out.getvalue() == ""


def test_heartbeat_off_a_terminal_says_the_stage_is_still_running():
    out = io.StringIO()
    rep = Reporter("crf plan", console=Console(file=out, width=200), heartbeat_s=0.2)
    with rep:
        rep("generate", "round 1")
        time.sleep(0.55)
    text = out.getvalue()
    assert text.count("generate: round 1: still running") >= 2, text


def test_live_line_on_a_terminal_keeps_finished_stages():
    out = io.StringIO()
    console = Console(file=out, force_terminal=True, width=120)
    with Reporter("crf demo", console=console, total=2) as rep:
        rep("scene", "generating seed 7")
        rep("planning", "tactics")
    text = out.getvalue()
    assert "done scene: generating seed 7" in text and "done planning: tactics" in text


def test_demo_phases_become_stages():
    from crf_compiler.commands.demo import _phase

    assert _phase("scene: generating seed 7") == ("scene", "generating seed 7")
    assert _phase("verifying the mission") == ("verifying the mission", "")


@pytest.mark.slow  # two demo runs, ~35 s each here
def test_demo_reports_its_phases_and_quiet_silences_them(tmp_path):
    runner = CliRunner()
    loud = runner.invoke(crf_main, ["demo", "--no-fly", "--out", str(tmp_path / "a")])
    assert loud.exit_code == 0, loud.output
    for phase in ("scene: generating seed 7", "planning:", "verifying the mission"):
        assert phase in loud.stderr
    quiet = runner.invoke(crf_main, ["demo", "--no-fly", "-q", "--out", str(tmp_path / "b")])
    assert quiet.exit_code == 0 and "crf demo: [" not in quiet.stderr
    assert "verdict: valid" in quiet.stdout
