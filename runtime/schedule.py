"""Plans to actions: per-UAV schedules of timed setpoints and sensor switches, and the
failsafe references (hold, trapezoidal legs home)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from verifier.plan import Plan, UavTrack


@dataclass(frozen=True, slots=True)
class SensorSwitch:
    t_s: float
    sensor: str
    task: str | None


class TrackReference:
    """Position/velocity setpoints along a plan track: straight segments at constant speed."""

    def __init__(self, track: UavTrack) -> None:
        wps = track.waypoints
        if not wps:
            raise ValueError(f"uavs.{track.uav}.waypoints: empty")
        self.t = [w.t_s for w in wps]
        self.p = [w.p for w in wps]
        for k in range(1, len(self.t)):
            if self.t[k] < self.t[k - 1]:
                raise ValueError(
                    f"uavs.{track.uav}.waypoints[{k}].t_s: time goes backwards "
                    f"({self.t[k]} < {self.t[k - 1]})"
                )
        self.sensor = [w.sensor for w in wps]
        self.provisional = [w.provisional for w in wps]
        self.task = [(w.task, w.action) for w in wps]
        self.k = 0
        self.end_s = self.t[-1]
        self.v = [self._seg_vel(k) for k in range(len(self.t))]

    def _seek(self, t_s: float) -> int:
        t, k = self.t, self.k
        if k > 0 and t_s < t[k]:
            k = 0
        while k + 1 < len(t) and t[k + 1] <= t_s:
            k += 1
        self.k = k
        return k

    def _vel(self, k: int) -> tuple[float, float, float]:
        return self.v[k] if 0 <= k < len(self.v) else (0.0, 0.0, 0.0)

    def _seg_vel(self, k: int) -> tuple[float, float, float]:
        if k < 0 or k + 1 >= len(self.t) or self.t[k + 1] <= self.t[k]:
            return (0.0, 0.0, 0.0)
        a, b, dt = self.p[k], self.p[k + 1], self.t[k + 1] - self.t[k]
        return ((b[0] - a[0]) / dt, (b[1] - a[1]) / dt, (b[2] - a[2]) / dt)

    def at(self, t_s: float):
        """(position, velocity, acceleration) commanded at t_s: the plan's position; its velocity
        blended linearly across each waypoint over half the shorter adjacent segment, which gives
        an acceleration feed-forward; at rest before the start and after the end."""
        zero = (0.0, 0.0, 0.0)
        if t_s <= self.t[0]:
            return self.p[0], zero, zero
        if t_s >= self.end_s:
            return self.p[-1], zero, zero
        k = self._seek(t_s)
        a, b = self.p[k], self.p[k + 1]
        dt = self.t[k + 1] - self.t[k]
        if dt <= 0:
            return b, zero, zero
        s = (t_s - self.t[k]) / dt
        pos = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]))
        v = self._vel(k)
        # blend with the neighbouring segment near the nearer waypoint
        if t_s - self.t[k] < self.t[k + 1] - t_s:
            j, tw = k - 1, self.t[k]
            other = self.t[k] - self.t[k - 1] if k > 0 else 0.0
        else:
            j, tw = k + 1, self.t[k + 1]
            other = self.t[k + 2] - self.t[k + 1] if k + 2 < len(self.t) else 0.0
        h = 0.5 * min(dt, other) if other > 0 else 0.0
        if h <= 0 or abs(t_s - tw) >= h:
            return pos, v, zero
        u = self._vel(j)
        w = 0.5 * (1.0 - abs(t_s - tw) / h)  # weight of the neighbour: 0.5 at the waypoint
        vb = (v[0] + w * (u[0] - v[0]), v[1] + w * (u[1] - v[1]), v[2] + w * (u[2] - v[2]))
        c = (1.0 if j > k else -1.0) / (2 * h)
        acc = (c * (u[0] - v[0]), c * (u[1] - v[1]), c * (u[2] - v[2]))
        return pos, vb, acc

    def task_at(self, t_s: float) -> tuple[str | None, str | None]:
        """(task, action) of the segment flown at t_s."""
        if t_s < self.t[0] or t_s >= self.end_s:
            return (None, None)
        return self.task[self._seek(t_s)]

    def sensor_at(self, t_s: float) -> str:
        """The sensor on during the segment flown at t_s ("off" outside the track)."""
        if t_s < self.t[0] or t_s >= self.end_s:
            return "off"
        return self.sensor[self._seek(t_s)]


def sensor_switches(track: UavTrack) -> list[SensorSwitch]:
    """The times at which the track's sensor changes."""
    out, cur = [], "off"
    for w in track.waypoints[:-1]:
        if w.sensor != cur:
            out.append(SensorSwitch(w.t_s, w.sensor, w.task))
            cur = w.sensor
    if cur != "off" and track.waypoints:
        out.append(SensorSwitch(track.waypoints[-1].t_s, "off", track.waypoints[-1].task))
    return out


def compile_schedules(plan: Plan) -> dict[str, tuple[TrackReference, list[SensorSwitch]]]:
    """Per UAV: its setpoint reference and its sensor switches."""
    return {uid: (TrackReference(tr), sensor_switches(tr)) for uid, tr in sorted(plan.uavs.items())}


class HoldReference:
    """Stay at a point (for good, or, on the ground, with nothing left to fly after end_s)."""

    def __init__(self, p: tuple[float, float, float], end_s: float = math.inf) -> None:
        self.p = p
        self.end_s = end_s

    def at(self, t_s: float):
        return self.p, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)

    def sensor_at(self, t_s: float) -> str:
        return "off"


@dataclass(frozen=True, slots=True)
class _Leg:
    t0: float
    a: tuple[float, float, float]
    u: tuple[float, float, float]  # unit direction
    dist: float
    v_max: float
    acc: float
    t_acc: float
    t_cruise: float

    @property
    def duration(self) -> float:
        return 2 * self.t_acc + self.t_cruise

    def at(self, t_s: float):
        tau = t_s - self.t0
        ta, tc, acc = self.t_acc, self.t_cruise, self.acc
        vp = acc * ta
        if tau <= ta:
            s, sd, sdd = 0.5 * acc * tau * tau, acc * tau, acc
        elif tau <= ta + tc:
            s, sd, sdd = 0.5 * acc * ta * ta + vp * (tau - ta), vp, 0.0
        else:
            r = min(tau - ta - tc, ta)
            s = 0.5 * acc * ta * ta + vp * tc + vp * r - 0.5 * acc * r * r
            sd, sdd = max(0.0, vp - acc * r), -acc if r < ta else 0.0
        a, u = self.a, self.u
        return (
            (a[0] + s * u[0], a[1] + s * u[1], a[2] + s * u[2]),
            (sd * u[0], sd * u[1], sd * u[2]),
            (sdd * u[0], sdd * u[1], sdd * u[2]),
        )


def _leg(t0: float, a, b, v_max: float, acc: float) -> _Leg:
    d = [b[i] - a[i] for i in range(3)]
    dist = math.sqrt(sum(c * c for c in d))
    u = tuple(c / dist for c in d) if dist > 0 else (0.0, 0.0, 0.0)
    if dist * acc < v_max * v_max:
        ta, tc = math.sqrt(dist / acc), 0.0
    else:
        ta, tc = v_max / acc, (dist - v_max * v_max / acc) / v_max
    return _Leg(t0, tuple(a), u, dist, v_max, acc, ta, tc)  # type: ignore[arg-type]


class LegsReference:
    """Straight legs flown one after another, each with a trapezoidal speed profile."""

    def __init__(
        self,
        t0: float,
        points: list[tuple[float, float, float]],
        speeds: list[float],
        acc_mps2: float,
    ) -> None:
        self.legs: list[_Leg] = []
        t = t0
        for a, b, v in zip(points, points[1:], speeds, strict=False):
            leg = _leg(t, a, b, v, acc_mps2)
            self.legs.append(leg)
            t += leg.duration
        self.final = points[-1]
        self.end_s = t

    def at(self, t_s: float):
        for leg in self.legs:
            if t_s < leg.t0 + leg.duration:
                return leg.at(max(t_s, leg.t0))
        return self.final, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)

    def sensor_at(self, t_s: float) -> str:
        return "off"


class BrakeThen:
    """Brake from velocity v0 at a constant deceleration to a stop, then follow `then`
    (built from the stop point and time)."""

    def __init__(self, t0: float, p0, v0, acc_mps2: float, then) -> None:
        sp = math.sqrt(sum(c * c for c in v0))
        self.t0, self.p0, self.v0 = t0, tuple(p0), tuple(v0)
        self.tb = sp / acc_mps2 if sp > 0 else 0.0
        self.dec = tuple(-acc_mps2 * c / sp for c in v0) if sp > 0 else (0.0, 0.0, 0.0)
        stop = tuple(self.p0[i] + 0.5 * self.v0[i] * self.tb for i in range(3))
        self.then = then(t0 + self.tb, stop)
        self.end_s = self.then.end_s

    def at(self, t_s: float):
        tau = t_s - self.t0
        if tau >= self.tb:
            return self.then.at(t_s)
        tau = max(0.0, tau)
        p = tuple(self.p0[i] + self.v0[i] * tau + 0.5 * self.dec[i] * tau * tau for i in range(3))
        v = tuple(self.v0[i] + self.dec[i] * tau for i in range(3))
        return p, v, self.dec

    def sensor_at(self, t_s: float) -> str:
        return "off"


def return_home(
    t0: float, p, pad, transit_m: float, limits, v=(0.0, 0.0, 0.0), way=None
) -> BrakeThen:
    """Brake to a stop, climb to the transit altitude (unless above), fly over the pad (through
    the points `way(stop_xy, z)` gives, around what must be avoided), land."""

    def legs(t1: float, q) -> LegsReference:
        z = max(q[2], transit_m)
        mid = [(x, y, z) for x, y in (way(q[:2], z) if way else [])]
        pts = [tuple(q), (q[0], q[1], z), *mid, (pad[0], pad[1], z), (pad[0], pad[1], pad[2])]
        speeds = [limits.climb_rate_mps, *[limits.cruise_speed_mps] * (len(mid) + 1),
                  limits.descent_rate_mps]  # fmt: skip
        return LegsReference(t1, pts, speeds, limits.accel_mps2)  # type: ignore[arg-type]

    return BrakeThen(t0, p, v, limits.accel_mps2, legs)
