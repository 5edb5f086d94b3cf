"""The cascaded quadrotor controller (position -> attitude -> body torques), in scalar Python math
(numpy on 3-vectors is several times slower at this size)."""

from __future__ import annotations

import math
from dataclasses import dataclass

G_MPS2 = 9.81


@dataclass(frozen=True, slots=True)
class Gains:
    """Controller gains: outer position loop, inner attitude loop (rad/s^2 per rad)."""

    kp: float = 1.6
    kd: float = 2.4
    kp_z: float = 2.0
    kd_z: float = 2.8
    k_att: float = 120.0
    k_rate: float = 20.0
    max_accel_h_mps2: float = 5.0
    max_accel_z_mps2: float = 5.0
    max_tilt_rad: float = 0.6


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def rotation(qw: float, qx: float, qy: float, qz: float) -> tuple[float, ...]:
    """Row-major 3x3 rotation matrix of a unit quaternion (w, x, y, z)."""
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    return (
        1 - 2 * (yy + zz),
        2 * (xy - wz),
        2 * (xz + wy),
        2 * (xy + wz),
        1 - 2 * (xx + zz),
        2 * (yz - wx),
        2 * (xz - wy),
        2 * (yz + wx),
        1 - 2 * (xx + yy),
    )


class QuadController:
    """Tracks position/velocity setpoints; returns (thrust_N, tau_x, tau_y, tau_z)."""

    def __init__(
        self,
        mass_kg: float,
        inertia: tuple[float, float, float],
        drag_coef: float,
        gains: Gains | None = None,
    ) -> None:
        self.m = mass_kg
        self.ix, self.iy, self.iz = inertia
        self.c = drag_coef
        self.g = gains or Gains()

    def accel_command(self, p, v, pr, vr, ar=(0.0, 0.0, 0.0)) -> tuple[float, float, float]:
        """Desired acceleration: feed-forward ar, position and velocity errors, still-air drag."""
        g = self.g
        ax = ar[0] + g.kp * (pr[0] - p[0]) + g.kd * (vr[0] - v[0])
        ay = ar[1] + g.kp * (pr[1] - p[1]) + g.kd * (vr[1] - v[1])
        az = ar[2] + g.kp_z * (pr[2] - p[2]) + g.kd_z * (vr[2] - v[2])
        h = math.hypot(ax, ay)
        if h > g.max_accel_h_mps2:
            ax, ay = ax * g.max_accel_h_mps2 / h, ay * g.max_accel_h_mps2 / h
        az = _clamp(az, -g.max_accel_z_mps2, g.max_accel_z_mps2)
        sp = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        k = self.c * sp / self.m  # cancel the still-air drag on the current velocity
        return ax + k * v[0], ay + k * v[1], az + k * v[2]

    def command(
        self, p, v, quat, omega, pr, vr, ar=(0.0, 0.0, 0.0), yaw_ref: float = 0.0
    ) -> tuple[float, float, float, float]:
        """One control step: thrust along body z and three body torques."""
        ax, ay, az = self.accel_command(p, v, pr, vr, ar)
        fx, fy, fz = self.m * ax, self.m * ay, self.m * (az + G_MPS2)
        fz = max(fz, 0.2 * self.m * G_MPS2)
        fh = math.hypot(fx, fy)
        lim = fz * math.tan(self.g.max_tilt_rad)
        if fh > lim:
            fx, fy = fx * lim / fh, fy * lim / fh
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        b3x, b3y, b3z = fx / fn, fy / fn, fz / fn
        r = rotation(*quat)
        thrust = fx * r[2] + fy * r[5] + fz * r[8]
        # desired frame: b2 = b3 x heading, b1 = b2 x b3
        cx, cy = math.cos(yaw_ref), math.sin(yaw_ref)
        b2x, b2y, b2z = -b3z * cy, b3z * cx, b3x * cy - b3y * cx
        n2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
        b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
        # e_R = 0.5 vee(Rd^T R - R^T Rd); M = Rd^T R with Rd columns b1, b2, b3
        m01 = b1x * r[1] + b1y * r[4] + b1z * r[7]
        m02 = b1x * r[2] + b1y * r[5] + b1z * r[8]
        m10 = b2x * r[0] + b2y * r[3] + b2z * r[6]
        m12 = b2x * r[2] + b2y * r[5] + b2z * r[8]
        m20 = b3x * r[0] + b3y * r[3] + b3z * r[6]
        m21 = b3x * r[1] + b3y * r[4] + b3z * r[7]
        ex, ey, ez = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)
        ka, kr = self.g.k_att, self.g.k_rate
        tx = self.ix * (-ka * ex - kr * omega[0])
        ty = self.iy * (-ka * ey - kr * omega[1])
        tz = self.iz * (-0.3 * ka * ez - kr * omega[2])
        return max(0.0, thrust), tx, ty, tz
