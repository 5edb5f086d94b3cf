"""Progress of long commands on stderr: which stage, which attempt, how long so far.

Everything that runs long reports through one callable, `progress(stage, detail)`: the
pipeline (grounding, planning, verifying, repairing), the LLM planner (each exchange with the
model) and the HTTP client (`retry`: a wait before the next attempt). `Reporter` turns these
calls into output:

- on a terminal, a live rich line (spinner, stage, detail, the stage's elapsed time and the
  total, optionally a bar over a known number of steps), each finished stage kept as a line;
- elsewhere (pipes, CI, logs), one plain line per stage, and a "still waiting" line every
  `heartbeat_s` so a slow server never leaves the log silent;
- with `quiet`, nothing.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, SpinnerColumn
from rich.text import Text

log = logging.getLogger(__name__)

ProgressFn = Callable[[str, str], None]
RETRY = "retry"  # a wait inside the current stage, not a stage of its own
HEARTBEAT_S = 15.0


def _secs(s: float) -> str:
    return f"{s:.1f} s" if s < 60 else f"{int(s // 60)} min {s % 60:04.1f} s"


class _Elapsed(ProgressColumn):
    """The current stage's elapsed time and the total, computed at each refresh (so the line
    keeps ticking while a request is in flight)."""

    def __init__(self, reporter: Reporter) -> None:
        super().__init__()
        self.reporter = reporter

    def render(self, task: Any) -> Text:
        r = self.reporter
        now = r.clock()
        return Text(f"{_secs(now - r.stage_t0)} (total {_secs(now - r.t0)})", style="cyan")


class Reporter:
    """A `progress(stage, detail)` callable for one command; use it as a context manager.

    `total`, when known, is the number of stages: the terminal line then shows a bar.
    """

    def __init__(
        self,
        command: str,
        *,
        quiet: bool = False,
        total: int | None = None,
        console: Console | None = None,
        heartbeat_s: float = HEARTBEAT_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.command = command
        self.quiet = quiet
        self.total = total
        self.console = console or Console(stderr=True, highlight=False)
        self.heartbeat_s = heartbeat_s
        self.clock = clock
        self.t0 = self.stage_t0 = clock()
        self.stage, self.detail, self.steps = "", "", 0
        self.events: list[tuple[float, str, str]] = []  # (elapsed, stage, detail), for tests
        self._live: Progress | None = None
        self._task: Any = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._beat: threading.Thread | None = None

    # --- the callback ---------------------------------------------------------------------

    def __call__(self, stage: str, detail: str = "") -> None:
        with self._lock:
            now = self.clock()
            self.events.append((now - self.t0, stage, detail))
            if self.quiet:
                return
            if stage == RETRY:
                self._line(f"{self.stage or 'request'}: {detail}", now)
                return
            self._finish_stage(now)
            self.stage, self.detail, self.stage_t0 = stage, detail, now
            self.steps += 1
            if self._live is not None:
                self._live.update(
                    self._task, description=self._describe(), completed=self.steps - 1
                )
            else:
                self._line(self._describe(), now)

    def note(self, message: str) -> None:
        """A line that is not a stage (e.g. why planning stopped), kept above the live line."""
        with self._lock:
            if not self.quiet:
                self._line(message, self.clock())

    # --- context manager --------------------------------------------------------------------

    def __enter__(self) -> Reporter:
        self.t0 = self.stage_t0 = self.clock()
        if self.quiet:
            return self
        if self.console.is_terminal:
            self._live = self._progress()
            self._live.start()
            self._task = self._live.add_task("starting", total=self.total)
        elif self.heartbeat_s > 0:
            self._beat = threading.Thread(target=self._heartbeat, daemon=True)
            self._beat.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        if self._beat is not None:
            self._beat.join(timeout=1.0)
        with self._lock:
            if self._live is not None:
                self._finish_stage(self.clock())
                if self.total:
                    self._live.update(self._task, completed=self.total)
                self._live.stop()
                self._live = None

    # --- output -------------------------------------------------------------------------

    def _describe(self) -> str:
        return f"{self.stage}: {self.detail}" if self.detail else self.stage

    def _line(self, text: str, now: float) -> None:
        stamp = f"[{_secs(now - self.t0):>9}]"
        if self._live is not None:
            self._live.console.print(Text(f"  {stamp} {text}"))
        else:
            self.console.print(Text(f"{self.command}: {stamp} {text}"), soft_wrap=True)

    def _finish_stage(self, now: float) -> None:
        """On a terminal, keep the stage that just ended as a line with its duration."""
        if self._live is not None and self.stage:
            took = _secs(now - self.stage_t0)
            self._live.console.print(Text(f"  done {self._describe()} ({took})", style="dim"))

    def _progress(self) -> Progress:
        columns: list[Any] = [SpinnerColumn(), "{task.description}"]
        if self.total:
            columns += [BarColumn(bar_width=20), MofNCompleteColumn()]
        columns.append(_Elapsed(self))
        return Progress(*columns, console=self.console, transient=True, refresh_per_second=4)

    def _heartbeat(self) -> None:
        """Off a terminal: say every `heartbeat_s` that the current stage is still running."""
        while not self._stop.wait(self.heartbeat_s):
            with self._lock:
                if self.stage:
                    now = self.clock()
                    self._line(
                        f"{self._describe()}: still running ({_secs(now - self.stage_t0)} in "
                        "this stage)",
                        now,
                    )


def reporter(command: str, quiet: bool = False, total: int | None = None) -> Reporter:
    """The stderr reporter for `crf COMMAND` (a terminal gets the live line)."""
    return Reporter(command, quiet=quiet, total=total, console=Console(file=sys.stderr))
