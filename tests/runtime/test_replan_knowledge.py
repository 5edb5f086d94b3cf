"""What a refine or new-program hook is told when mapping reveals obstacles (issue 18): the
camera frame asks without the step's states, and the recall program then found no airborne UAV
("UAV1 is airborne and the program gives it nothing to do") on the six- and nine-UAV flights."""

from __future__ import annotations

from types import SimpleNamespace

from runtime.replan import _knowledge


def _sim():
    return SimpleNamespace(
        plan=None,
        uavs={"UAV1": SimpleNamespace(mode="plan"), "UAV2": SimpleNamespace(mode="landed")},
        ground=SimpleNamespace(discovered={"obstacle-4": 356.0}),
        alerted=["wind-1"],
        last_state={
            "UAV1": ((10.0, -5.0, 30.0), (0.0,) * 3),
            "UAV2": ((0.0, 20.0, 0.0), (0.0,) * 3),
        },
    )


def test_knowledge_asked_from_a_camera_frame_has_this_steps_positions():
    kn = _knowledge(_sim(), 360.0, None)
    assert kn.positions == {"UAV1": (10.0, -5.0, 30.0), "UAV2": (0.0, 20.0, 0.0)}
    assert kn.modes == {"UAV1": "plan", "UAV2": "landed"}
    assert kn.discovered_obstacles == {"obstacle-4": 356.0} and kn.alerted_wind_zones == ("wind-1",)


def test_states_given_by_the_caller_come_first():
    S = {"UAV1": ((1.0, 2.0, 3.0), (0.0,) * 3)}
    assert _knowledge(_sim(), 360.0, S).positions == {"UAV1": (1.0, 2.0, 3.0)}
