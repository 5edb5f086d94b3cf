"""Helpers shared by the checks: violation windows, their merging, and diagnostics built from them."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from dsl.diagnostics import Counterexample, Diagnostic, Related
from dsl.span import Span

MAX_WINDOWS_PER_KEY = 3  # report at most this many windows per rule and UAV (pair)
MERGE_GAP_S = 1e-6


@dataclass
class Hit:
    """A violation on one interval of the timeline: its window, its worst instant and value.

    `badness` orders hits of one key (larger is worse); `key` groups hits that describe the
    same rule and UAV (pair) so that contiguous windows merge into one diagnostic."""

    key: tuple
    t_lo: float
    t_hi: float
    t_worst: float
    value: float
    badness: float
    positions: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    uav: str = ""  # whose action is blamed (its span becomes the related span)
    info: dict[str, Any] = field(default_factory=dict)


def merge_hits(hits: Iterable[Hit]) -> list[tuple[Hit, tuple[float, float], int]]:
    """Group hits by key, merge contiguous windows, keep the worst hit of each window.

    Returns (worst hit, merged window, number of further windows left out) per reported
    window, at most MAX_WINDOWS_PER_KEY per key, in key order then time order."""
    by_key: dict[tuple, list[Hit]] = {}
    for h in hits:
        by_key.setdefault(h.key, []).append(h)
    out = []
    for key in sorted(by_key, key=repr):
        items = sorted(by_key[key], key=lambda h: (h.t_lo, h.t_hi))
        windows: list[tuple[Hit, list[float]]] = []
        for h in items:
            if windows and h.t_lo <= windows[-1][1][1] + MERGE_GAP_S:
                worst, win = windows[-1]
                win[1] = max(win[1], h.t_hi)
                if h.badness > worst.badness:
                    windows[-1] = (h, win)
            else:
                windows.append((h, [h.t_lo, h.t_hi]))
        shown = windows[:MAX_WINDOWS_PER_KEY]
        more = len(windows) - len(shown)
        for i, (h, win) in enumerate(shown):
            out.append((h, (win[0], win[1]), more if i == len(shown) - 1 else 0))
    return out


def diagnostics_from_hits(
    code: str,
    hits: Iterable[Hit],
    ctx,
    *,
    span: Span | None,
    limit: float | None,
    describe: Callable[[Hit, tuple[float, float]], str],
    hint: Callable[[Hit], str] | str,
    related_message: Callable[[Hit], str] | None = None,
) -> list[Diagnostic]:
    """One diagnostic per merged violation window, with counterexample and spans."""
    out = []
    for h, window, more in merge_hits(hits):
        message = describe(h, window)
        extra = dict(h.info)
        if more:
            message += f" ({more} more window{'s' if more > 1 else ''} not shown)"
            extra["more_windows"] = more
        cex = Counterexample(
            t_s=h.t_worst,
            window_s=window,
            positions=h.positions,
            value=h.value,
            limit=limit,
            extra=extra,
        )
        related = ()
        if h.uav and h.uav in ctx.tracks:
            rspan = ctx.tracks[h.uav].span_at(h.t_worst)
            if rspan is not None:
                msg = related_message(h) if related_message else _default_related(ctx, h)
                related = (Related(msg, rspan),)
        text = hint(h) if callable(hint) else hint
        out.append(Diagnostic(code, message, span, related, text, cex))
    return out


def _default_related(ctx, h: Hit) -> str:
    wp = ctx.tracks[h.uav].waypoint_at(h.t_worst)
    what = wp.action or "flying"
    task = f" (task {wp.task})" if wp.task else ""
    return f"{h.uav} is {_gerund(what)} here{task}"


def _gerund(action: str) -> str:
    words = {
        "goto": "flying to a point",
        "scan": "scanning",
        "orbit": "orbiting",
        "station": "stationed",
        "relay": "relaying",
        "takeoff": "taking off",
        "land": "landing",
        "return": "returning",
        "transit": "in transit",
    }
    return words.get(action, action)


def pos(p) -> tuple[float, float, float]:
    """A position as a plain float triple."""
    return (float(p[0]), float(p[1]), float(p[2]))


def fmt_m(x: float) -> str:
    """A distance for messages: 612.4 m, 400 m."""
    return f"{x:.0f} m" if abs(x - round(x)) < 1e-9 else f"{x:.1f} m"


class CheckIncomplete(Exception):
    """A bounded computation inside a check could not finish: the verdict becomes unknown."""
