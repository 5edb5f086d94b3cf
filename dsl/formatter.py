"""The canonical layout of mission programs; comments are kept in place."""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal

from dsl import ast as A

INDENT = "  "


@dataclass(frozen=True, slots=True)
class _Line:
    text: str
    depth: int
    start_line: int  # source lines this output line stands for (for placing comments)
    end_line: int


def fmt_number(v: float) -> str:
    """Plain decimal, the only form the grammar's NUMBER has (no exponent, no `inf`), with the
    digits of `repr`: the shortest text that reads back as the same float."""
    v = float(v)
    if not math.isfinite(v):  # the parser never builds one; an AST made elsewhere might
        raise ValueError(f"{v} cannot be written in the mission language")
    if v == 0:
        return "0"  # and not "-0"
    text = format(Decimal(repr(v)), "f")
    return text.rstrip("0").rstrip(".") if "." in text else text


def fmt_quantity(q: A.Quantity) -> str:
    num = fmt_number(q.value)
    return f"{num}%" if q.unit == "%" else f"{num} {q.unit}"


def fmt_string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def fmt_point(p: A.Point) -> str:
    if isinstance(p, A.Coord):
        parts = [fmt_number(p.x), fmt_number(p.y)] + ([fmt_number(p.z)] if p.z is not None else [])
        return "(" + ", ".join(parts) + ")"
    if isinstance(p, A.BasePoint):
        return "base"
    if isinstance(p, A.CenterOf):
        return f"center of {fmt_region(p.region)}"
    if isinstance(p, A.ObjectPoint):
        return f"object {fmt_string(p.label)}"
    raise TypeError(p)


def fmt_region(r: A.Region) -> str:
    if isinstance(r, A.ZoneRegion):
        return "zone"
    if isinstance(r, A.AreaRegion):
        return "area"
    if isinstance(r, A.SectorRegion):
        return f"sector {r.name.text}"
    if isinstance(r, A.CircleRegion):
        return f"circle {fmt_point(r.center)} radius {fmt_quantity(r.radius)}"
    if isinstance(r, A.RectRegion):
        return f"rect {fmt_point(r.corner_a)} {fmt_point(r.corner_b)}"
    if isinstance(r, A.PolygonRegion):
        return "polygon " + " ".join(fmt_point(p) for p in r.vertices)
    if isinstance(r, A.ObjectRegion):
        return f"object {fmt_string(r.label)}"
    raise TypeError(r)


def fmt_condition(c: A.Condition) -> str:
    return " and ".join(_fmt_atom(a) for a in c.atoms)


def _fmt_atom(a: A.CondAtom) -> str:
    if isinstance(a, A.DoneCond):
        return f"{a.task.text}.done"
    if isinstance(a, A.CoveredCond):
        return f"{a.task.text}.covered({fmt_region(a.region)}, {fmt_quantity(a.percent)})"
    if isinstance(a, A.TimeCond):
        return f"time >= {fmt_quantity(a.at)}"
    raise TypeError(a)


def _fmt_option(o: A.Option) -> str:
    if o.key == "laps":
        return f"laps {fmt_number(o.value)}"  # type: ignore[arg-type]
    if o.key == "with":
        return f"with {o.value}"
    return f"{o.key} {fmt_quantity(o.value)}"  # type: ignore[arg-type]


def _options(options: tuple[A.Option, ...]) -> str:
    return "".join(" " + _fmt_option(o) for o in options)


def _until(c: A.Condition | None) -> str:
    return f" until {fmt_condition(c)}" if c is not None else ""


def fmt_constraint(c: A.Constraint) -> str:
    if isinstance(c, A.LinkConstraint):
        return f"link {c.a.text} -- {c.b.text} <= {fmt_quantity(c.limit)}"
    if isinstance(c, A.AltitudeConstraint):
        tail = " over unmapped" if c.over_unmapped else ""
        return f"altitude {c.uav.text} {c.op} {fmt_quantity(c.limit)}{tail}"
    if isinstance(c, A.BandConstraint):
        return (
            f"altitude {c.uav.text} in {fmt_quantity(c.low)} .. {fmt_quantity(c.high)} "
            f"during {c.task.text}"
        )
    if isinstance(c, A.SeparationConstraint):
        return f"separation >= {fmt_quantity(c.distance)}"
    if isinstance(c, A.ClearanceConstraint):
        return f"clearance >= {fmt_quantity(c.distance)}"
    if isinstance(c, A.AvoidConstraint):
        tail = f" margin {fmt_quantity(c.margin)}" if c.margin is not None else ""
        return f"avoid {fmt_region(c.region)}{tail}"
    if isinstance(c, A.AvoidWindConstraint):
        tail = f" margin {fmt_quantity(c.margin)}" if c.margin is not None else ""
        return f"avoid wind_zones{tail}"
    if isinstance(c, A.GeofenceConstraint):
        return f"geofence {fmt_region(c.region)}"
    if isinstance(c, A.DeadlineConstraint):
        return f"deadline {fmt_quantity(c.limit)}"
    if isinstance(c, A.CoverConstraint):
        return f"cover {fmt_region(c.region)} with {c.sensor} >= {fmt_quantity(c.percent)}"
    raise TypeError(c)


def fmt_action(a: A.Action) -> str:
    if isinstance(a, A.Takeoff):
        return f"takeoff {fmt_quantity(a.altitude)}"
    if isinstance(a, A.Goto):
        return f"goto {fmt_point(a.target)}{_options(a.options)}"
    if isinstance(a, A.Scan):
        return (
            f"scan {fmt_region(a.region)} with {a.sensor} pattern {a.pattern} "
            f"altitude {fmt_quantity(a.altitude)}{_options(a.options)}"
        )
    if isinstance(a, A.Orbit):
        return (
            f"orbit {fmt_point(a.center)} radius {fmt_quantity(a.radius)} "
            f"altitude {fmt_quantity(a.altitude)}{_options(a.options)}"
        )
    if isinstance(a, A.Station):
        return f"station {fmt_point(a.point)} altitude {fmt_quantity(a.altitude)}{_until(a.until)}"
    if isinstance(a, A.Relay):
        served = ", ".join(n.text for n in a.served)
        return f"relay {served} altitude {fmt_quantity(a.altitude)}{_until(a.until)}"
    if isinstance(a, A.Hold):
        return (
            f"hold {fmt_quantity(a.duration)}"
            if a.duration is not None
            else f"hold{_until(a.until)}"
        )
    if isinstance(a, A.Return):
        return "return"
    if isinstance(a, A.Land):
        return "land"
    raise TypeError(a)


def _item_lines(item: A.Item) -> list[_Line]:
    s = item.span
    if isinstance(item, A.FleetBlock):
        body = [
            _Line(f"{b.uav.text} as {b.role.text}", 1, b.span.line, b.span.end_line)
            for b in item.bindings
        ]
        header = "fleet {"
    elif isinstance(item, A.ConstraintsBlock):
        body = [_Line(fmt_constraint(c), 1, c.span.line, c.span.end_line) for c in item.constraints]
        header = "constraints {"
    else:
        after = f" after {fmt_condition(item.after)}" if item.after is not None else ""
        header = f"task {item.name.text} by {item.uav.text}{after} {{"
        body = [_Line(fmt_action(a), 1, a.span.line, a.span.end_line) for a in item.actions]
    return [_Line(header, 0, s.line, s.line), *body, _Line("}", 0, s.end_line, s.end_line)]


def format_program(program: A.Program) -> str:
    """The canonical text of a program: one statement per line, two-space indents, one blank
    line between top-level items; every comment kept, before or after the statement it was at."""
    blocks: list[list[_Line]] = [
        [_Line(f"mission {fmt_string(program.name)}", 0, program.span.line, program.span.line)]
    ]
    blocks += [_item_lines(item) for item in program.items]
    lines: list[_Line | None] = []  # None is a blank line
    for i, block in enumerate(blocks):
        if i:
            lines.append(None)
        lines.extend(block)
    return _render_with_comments(lines, list(program.comments))


def _render_with_comments(lines: list[_Line | None], comments: list[A.Comment]) -> str:
    comments = sorted(comments, key=lambda c: (c.span.line, c.span.column))
    real = [(i, ln) for i, ln in enumerate(lines) if ln is not None]
    trailing: dict[int, list[str]] = {}  # the first rides on the statement, the rest follow it
    leading: dict[int, list[str]] = {}
    tail: list[str] = []
    for c in comments:
        owners = [i for i, ln in real if ln.start_line <= c.span.line <= ln.end_line]
        if owners:  # a comment on a statement's lines stays with that statement
            trailing.setdefault(owners[-1], []).append(c.text)
            continue
        nxt = next((i for i, ln in real if ln.start_line > c.span.line), None)
        if nxt is None:
            tail.append(c.text)
        else:
            leading.setdefault(nxt, []).append(c.text)
    out: list[str] = []
    for i, ln in enumerate(lines):
        if ln is None:
            out.append("")
            continue
        pad = INDENT * ln.depth
        for text in leading.get(i, []):
            # A comment before a block's closing brace stays inside the block.
            depth = ln.depth + 1 if ln.text == "}" else ln.depth
            out.append(INDENT * depth + text)
        line = pad + ln.text
        extra = trailing.get(i, [])
        if extra:
            line += "  " + extra[0]
        out.append(line)
        inner = INDENT * (ln.depth + 1) if ln.text.endswith("{") else pad
        out.extend(inner + text for text in extra[1:])
    out.extend(tail)
    return "\n".join(out) + "\n"
