"""Lark parse tree -> AST. One method per grammar rule; an unhandled rule fails loudly."""

from __future__ import annotations

from lark import Token, Transformer, v_args

from dsl import ast as A
from dsl.span import Span


class _Builder(Transformer):
    def __init__(self, filename: str) -> None:
        super().__init__()
        self.file = filename

    # -- helpers -------------------------------------------------------------------------------
    def _span(self, meta) -> Span:
        return Span(meta.line, meta.column, meta.end_line, meta.end_column, self.file)

    def _tok_span(self, tok: Token) -> Span:
        return Span(tok.line, tok.column, tok.end_line, tok.end_column, self.file)

    def _name(self, tok: Token) -> A.Name:
        return A.Name(str(tok), self._tok_span(tok))

    def __default__(self, data, children, meta):
        raise NotImplementedError(f"grammar rule {data!r} has no AST builder")

    # -- tokens-as-rules -----------------------------------------------------------------------
    @v_args(meta=True, inline=True)
    def quantity(self, meta, number, unit):
        return A.Quantity(float(number), unit, self._span(meta))

    @v_args(inline=True)
    def unit(self, tok):
        return str(tok)

    @v_args(inline=True)
    def sensor(self, tok):
        return str(tok)

    @v_args(inline=True)
    def pattern(self, tok):
        return str(tok)

    @v_args(inline=True)
    def cmp(self, tok):
        return str(tok)

    @v_args(inline=True)
    def role_name(self, tok):
        return self._name(tok)

    @v_args(meta=True, inline=True)
    def base_kw(self, meta):
        return A.Name("base", self._span(meta))

    @v_args(inline=True)
    def link_peer(self, peer):
        return peer if isinstance(peer, A.Name) else self._name(peer)

    # -- program and declarations -----------------------------------------------------------------
    @v_args(meta=True, inline=True)
    def start(self, meta, mission, *items):
        return A.Program(mission, tuple(items), (), self._span(meta))

    @v_args(inline=True)
    def mission_decl(self, string):
        return _unquote(string)

    @v_args(meta=True, inline=True)
    def fleet_block(self, meta, *bindings):
        return A.FleetBlock(tuple(bindings), self._span(meta))

    @v_args(meta=True, inline=True)
    def binding(self, meta, uav, role):
        return A.Binding(self._name(uav), role, self._span(meta))

    @v_args(meta=True, inline=True)
    def constraints_block(self, meta, *constraints):
        return A.ConstraintsBlock(tuple(constraints), self._span(meta))

    @v_args(meta=True, inline=True)
    def link_c(self, meta, a, b, limit):
        return A.LinkConstraint(self._name(a), b, limit, self._span(meta))

    @v_args(meta=True, inline=True)
    def altitude_c(self, meta, uav, op, limit, over=None):
        return A.AltitudeConstraint(self._name(uav), op, limit, over is not None, self._span(meta))

    @v_args(inline=True)
    def over_unmapped(self):
        return True

    @v_args(meta=True, inline=True)
    def band_c(self, meta, uav, low, high, task):
        return A.BandConstraint(self._name(uav), low, high, self._name(task), self._span(meta))

    @v_args(meta=True, inline=True)
    def separation_c(self, meta, distance):
        return A.SeparationConstraint(distance, self._span(meta))

    @v_args(meta=True, inline=True)
    def clearance_c(self, meta, distance):
        return A.ClearanceConstraint(distance, self._span(meta))

    @v_args(meta=True, inline=True)
    def avoid_c(self, meta, region, margin=None):
        return A.AvoidConstraint(region, margin, self._span(meta))

    @v_args(meta=True, inline=True)
    def avoid_wind_c(self, meta, margin=None):
        return A.AvoidWindConstraint(margin, self._span(meta))

    @v_args(inline=True)
    def margin(self, quantity):
        return quantity

    @v_args(meta=True, inline=True)
    def geofence_c(self, meta, region):
        return A.GeofenceConstraint(region, self._span(meta))

    @v_args(meta=True, inline=True)
    def deadline_c(self, meta, limit):
        return A.DeadlineConstraint(limit, self._span(meta))

    @v_args(meta=True, inline=True)
    def cover_c(self, meta, region, sensor, percent):
        return A.CoverConstraint(region, sensor, percent, self._span(meta))

    @v_args(meta=True, inline=True)
    def task(self, meta, name, uav, *rest):
        after = None
        if rest and isinstance(rest[0], A.Condition):
            after, rest = rest[0], rest[1:]
        return A.Task(self._name(name), self._name(uav), after, tuple(rest), self._span(meta))

    @v_args(inline=True)
    def after(self, condition):
        return condition

    # -- actions --------------------------------------------------------------------------------
    @v_args(meta=True, inline=True)
    def takeoff(self, meta, altitude):
        return A.Takeoff(altitude, self._span(meta))

    @v_args(meta=True, inline=True)
    def goto(self, meta, target, *options):
        return A.Goto(target, tuple(options), self._span(meta))

    @v_args(meta=True, inline=True)
    def scan(self, meta, region, sensor, pattern, altitude, *options):
        return A.Scan(region, sensor, pattern, altitude, tuple(options), self._span(meta))

    @v_args(meta=True, inline=True)
    def orbit(self, meta, center, radius, altitude, *options):
        return A.Orbit(center, radius, altitude, tuple(options), self._span(meta))

    @v_args(meta=True, inline=True)
    def station(self, meta, point, altitude, until=None):
        return A.Station(point, altitude, until, self._span(meta))

    @v_args(meta=True, inline=True)
    def relay(self, meta, _kw, *rest):
        until = rest[-1] if isinstance(rest[-1], A.Condition) else None
        core = rest[:-1] if until is not None else rest
        served, altitude = core[:-1], core[-1]
        return A.Relay(tuple(self._name(t) for t in served), altitude, until, self._span(meta))

    @v_args(meta=True, inline=True)
    def hold(self, meta, duration):
        return A.Hold(duration, None, self._span(meta))

    @v_args(meta=True, inline=True)
    def hold_until(self, meta, until):
        return A.Hold(None, until, self._span(meta))

    @v_args(meta=True, inline=True)
    def return_(self, meta):
        return A.Return(self._span(meta))

    @v_args(meta=True, inline=True)
    def land(self, meta):
        return A.Land(self._span(meta))

    @v_args(inline=True)
    def until(self, condition):
        return condition

    @v_args(meta=True, inline=True)
    def altitude_option(self, meta, q):
        return A.Option("altitude", q, self._span(meta))

    @v_args(meta=True, inline=True)
    def speed_option(self, meta, q):
        return A.Option("speed", q, self._span(meta))

    @v_args(meta=True, inline=True)
    def spacing_option(self, meta, q):
        return A.Option("spacing", q, self._span(meta))

    @v_args(meta=True, inline=True)
    def laps_option(self, meta, number):
        return A.Option("laps", float(number), self._span(meta))

    @v_args(meta=True, inline=True)
    def sensor_option(self, meta, sensor):
        return A.Option("with", sensor, self._span(meta))

    # -- regions, points, conditions ---------------------------------------------------------------
    @v_args(meta=True, inline=True)
    def zone_r(self, meta):
        return A.ZoneRegion(self._span(meta))

    @v_args(meta=True, inline=True)
    def area_r(self, meta):
        return A.AreaRegion(self._span(meta))

    @v_args(meta=True, inline=True)
    def sector_r(self, meta, name):
        return A.SectorRegion(self._name(name), self._span(meta))

    @v_args(meta=True, inline=True)
    def circle_r(self, meta, center, radius):
        return A.CircleRegion(center, radius, self._span(meta))

    @v_args(meta=True, inline=True)
    def rect_r(self, meta, a, b):
        return A.RectRegion(a, b, self._span(meta))

    @v_args(meta=True, inline=True)
    def polygon_r(self, meta, *points):
        return A.PolygonRegion(tuple(points), self._span(meta))

    @v_args(meta=True, inline=True)
    def object_r(self, meta, label):
        return A.ObjectRegion(_unquote(label), self._span(meta))

    @v_args(meta=True, inline=True)
    def coord(self, meta, x, y, z=None):
        return A.Coord(float(x), float(y), None if z is None else float(z), self._span(meta))

    @v_args(meta=True, inline=True)
    def base_p(self, meta):
        return A.BasePoint(self._span(meta))

    @v_args(meta=True, inline=True)
    def center_p(self, meta, region):
        return A.CenterOf(region, self._span(meta))

    @v_args(meta=True, inline=True)
    def object_p(self, meta, label):
        return A.ObjectPoint(_unquote(label), self._span(meta))

    @v_args(meta=True, inline=True)
    def condition(self, meta, *atoms):
        return A.Condition(tuple(atoms), self._span(meta))

    @v_args(meta=True, inline=True)
    def done_c(self, meta, task):
        return A.DoneCond(self._name(task), self._span(meta))

    @v_args(meta=True, inline=True)
    def covered_c(self, meta, task, region, percent):
        return A.CoveredCond(self._name(task), region, percent, self._span(meta))

    @v_args(meta=True, inline=True)
    def time_c(self, meta, at):
        return A.TimeCond(at, self._span(meta))


def _unquote(tok: Token) -> str:
    body = str(tok)[1:-1]
    return body.replace('\\"', '"').replace("\\\\", "\\")


def build_ast(tree, filename: str) -> A.Program:
    return _Builder(filename).transform(tree)
