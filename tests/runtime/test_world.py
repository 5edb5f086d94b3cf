"""The MuJoCo world: geoms built from Solids agree with them; rates and markers as required."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from runtime.params import SimSettings
from runtime.scene_view import scene_view
from runtime.world import build_spec, build_world
from tests.support.runtime_plans import scene

OBSTACLES = [
    {
        "id": "o1",
        "kind": "box",
        "center": [650, 0],
        "size_m": [20, 10],
        "height_m": 30,
        "yaw_deg": 20,
        "label": "b",
    },
    {"id": "o2", "kind": "cylinder", "center": [700, 100], "radius_m": 6, "height_m": 40},
    {
        "id": "o3",
        "kind": "wall",
        "start": [600, -100],
        "end": [650, -60],
        "thickness_m": 2,
        "height_m": 15,
    },
]


@pytest.fixture(scope="module")
def world_and_scene():
    sc = scene(
        obstacles=OBSTACLES, survivors=[{"id": "s1", "position": [750, 0, 0], "thermal": 0.9}]
    )
    return build_world(scene_view(sc), SimSettings(), ["UAV1", "UAV2", "UAV3"]), sc


def test_geom_poses_equal_solids(world_and_scene):
    world, sc = world_and_scene
    m, d = world.model, world.data
    for ob in sc.obstacles:
        s = ob.solid()
        gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"obstacle:{ob.id}")
        np.testing.assert_allclose(d.geom_xpos[gid], s.center, atol=1e-9)
        R = d.geom_xmat[gid].reshape(3, 3)
        if s.kind == "box":
            assert m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX
            np.testing.assert_allclose(m.geom_size[gid], s.half_extents, atol=1e-9)
            assert math.atan2(R[1, 0], R[0, 0]) == pytest.approx(
                math.remainder(s.yaw_rad, 2 * math.pi), abs=1e-9
            )
        else:
            assert m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_CYLINDER
            np.testing.assert_allclose(m.geom_size[gid][:2], (s.radius, s.half_height), atol=1e-9)
        # the solid stands on the ground: bottom at z = 0
        assert d.geom_xpos[gid][2] - m.geom_size[gid][2 if s.kind == "box" else 1] == pytest.approx(
            0.0, abs=1e-9
        )


def test_wall_is_a_box_between_its_end_points(world_and_scene):
    world, _ = world_and_scene
    gid = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, "obstacle:o3")
    assert world.model.geom_size[gid][0] == pytest.approx(math.hypot(50, 40) / 2)
    np.testing.assert_allclose(world.data.geom_xpos[gid][:2], (625, -80), atol=1e-9)


def test_survivors_are_non_colliding_markers_and_uavs_are_actuated(world_and_scene):
    world, _ = world_and_scene
    m = world.model
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "survivor:s1")
    assert sid >= 0 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "survivor:s1") == -1
    assert m.nu == 4 * 3  # thrust + three body torques per UAV
    assert m.nmesh == 0
    assert m.body_mass[world.uavs["UAV1"].body_id] == pytest.approx(1.5)


def test_spec_has_radians_and_no_assets(world_and_scene):
    _, sc = world_and_scene
    spec = build_spec(scene_view(sc), SimSettings(), ["UAV1"])
    assert spec.compiler.degree is False or spec.compiler.degree == 0
    xml = spec.to_xml()
    assert 'angle="radian"' in xml and "file=" not in xml


@pytest.mark.parametrize("rate", [33.0, 150.0, 300.0])
def test_control_rate_must_be_a_whole_multiple(rate):
    with pytest.raises(ValueError, match="whole multiple"):
        SimSettings(physics_dt_s=0.01, control_rate_hz=rate).control_substeps()


def test_control_substeps():
    assert SimSettings(physics_dt_s=0.01, control_rate_hz=50).control_substeps() == 2
    assert SimSettings().control_substeps() == 4
    assert SimSettings(physics_dt_s=0.01, control_rate_hz=100).control_substeps() == 1
