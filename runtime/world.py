"""The MuJoCo world built from a scene with mujoco.MjSpec: ground, obstacles, survivor markers,
mesh-free quadrotors (box airframe, thrust plus three body torques)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from runtime.params import SimSettings
from runtime.scene_view import SceneView

# Geom groups: mapping rays see only group 0 (ground and obstacles).
GROUP_WORLD, GROUP_UAV, GROUP_MARKER = 0, 1, 2
AIRFRAME_HALF_M = (0.35, 0.35, 0.08)  # horizontal circumradius ~0.5 m, the KB's airframe radius
INERTIA_KGM2 = (0.02, 0.02, 0.04)
MAX_THRUST_N = 40.0
MAX_TORQUE_NM = 2.0


@dataclass(frozen=True, slots=True)
class UavHandles:
    """Indices of one quadrotor in the compiled model."""

    uav: str
    body_id: int
    geom_id: int
    qpos_adr: int
    qvel_adr: int
    act_thrust: int  # then the three torques follow


@dataclass(slots=True)
class World:
    """The compiled model and data, with the indices the runtime needs."""

    model: mujoco.MjModel
    data: mujoco.MjData
    spec: mujoco.MjSpec
    uavs: dict[str, UavHandles]
    obstacle_geoms: dict[int, str]  # geom id -> obstacle id
    ground_geom: int
    rest_height_m: float


def yaw_quat(yaw_rad: float) -> list[float]:
    """Quaternion (w, x, y, z) of a rotation by yaw about z."""
    return [math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)]


def build_spec(view: SceneView, settings: SimSettings, uav_ids: list[str]) -> mujoco.MjSpec:
    """The scene as an MjSpec (no asset files, angles in radians)."""
    spec = mujoco.MjSpec()
    spec.modelname = view.name
    spec.compiler.degree = False
    spec.option.timestep = settings.physics_dt_s
    half_w = max(abs(c) for c in (*view.area_min, *view.area_max)) + 200.0
    spec.worldbody.add_geom(
        name="ground",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[half_w, half_w, 1.0],
        group=GROUP_WORLD,
        rgba=[0.5, 0.5, 0.45, 1],
    )
    for s in view.solids:
        kind = mujoco.mjtGeom.mjGEOM_BOX if s.kind == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
        size = (
            list(s.half_extents) if s.kind == "box" else [s.half_extents[0], s.half_extents[2], 0.0]
        )
        spec.worldbody.add_geom(
            name=f"obstacle:{s.obstacle_id}",
            type=kind,
            size=size,
            pos=list(s.center),
            quat=yaw_quat(s.yaw_rad),
            group=GROUP_WORLD,
            rgba=[0.6, 0.3, 0.2, 1],
        )
    for sv in view.survivors:
        spec.worldbody.add_site(
            name=f"survivor:{sv.survivor_id}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[1.0, 0, 0],
            pos=list(sv.position),
            group=GROUP_MARKER,
            rgba=[1, 0, 0, 1],
        )
    for uid in uav_ids:
        _add_quadrotor(spec, uid, view.pads[uid], settings.mass_kg)
    return spec


def _add_quadrotor(
    spec: mujoco.MjSpec, uid: str, pad: tuple[float, float, float], mass_kg: float
) -> None:
    body = spec.worldbody.add_body(
        name=f"uav:{uid}", pos=[pad[0], pad[1], pad[2] + AIRFRAME_HALF_M[2]]
    )
    body.add_freejoint(name=f"free:{uid}")
    body.mass = mass_kg
    body.inertia = list(INERTIA_KGM2)
    body.ipos = [0.0, 0.0, 0.0]
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.explicitinertial = True
    body.add_geom(
        name=f"airframe:{uid}",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(AIRFRAME_HALF_M),
        group=GROUP_UAV,
        rgba=[0.1, 0.2, 0.8, 1],
    )
    body.add_site(name=f"rotor:{uid}", pos=[0, 0, 0])
    gears = ([0, 0, 1, 0, 0, 0], [0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1])
    ranges = ([0.0, MAX_THRUST_N], *([-MAX_TORQUE_NM, MAX_TORQUE_NM],) * 3)
    for name, gear, rng in zip(("thrust", "tau_x", "tau_y", "tau_z"), gears, ranges, strict=True):
        spec.add_actuator(
            name=f"{name}:{uid}",
            trntype=mujoco.mjtTrn.mjTRN_SITE,
            target=f"rotor:{uid}",
            gear=gear,
            ctrllimited=1,
            ctrlrange=rng,
        )


def build_world(view: SceneView, settings: SimSettings, uav_ids: list[str]) -> World:
    """Compile the scene into a MuJoCo model and data ready to step."""
    missing = [u for u in uav_ids if u not in view.pads]
    if missing:
        raise ValueError(f"uavs: the plan flies {missing} but the scene has no pad for them")
    spec = build_spec(view, settings, uav_ids)
    model = spec.compile()
    data = mujoco.MjData(model)
    uavs = {}
    for uid in uav_ids:
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"uav:{uid}")
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"free:{uid}")
        uavs[uid] = UavHandles(
            uid,
            bid,
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"airframe:{uid}"),
            int(model.jnt_qposadr[jid]),
            int(model.jnt_dofadr[jid]),
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"thrust:{uid}"),
        )
    obstacle_geoms = {
        mujoco.mj_name2id(
            model, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle:{s.obstacle_id}"
        ): s.obstacle_id
        for s in view.solids
    }
    mujoco.mj_forward(model, data)
    ground = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "ground")
    return World(model, data, spec, uavs, obstacle_geoms, ground, AIRFRAME_HALF_M[2])
