"""Scene file I/O: read a crf-scene/1 file or parsed JSON into a validated Scene.

Kept apart from the model (`scene.py`) so that the model imports nothing of the parser:
scene_io -> scene_parse -> (feasibility, scene), and nothing points back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from knowledge_base.safe_input import InputError, check_plain, load_json, read_text
from knowledge_base.scene import Scene, SceneError
from knowledge_base.scene_parse import parse_scene


def read_scene_file(path: Path, fleet_ids: Any = None) -> Scene:
    """Read a scene file; every failure (unreadable, too large, not UTF-8, bad JSON, numbers
    out of range, bad fields, infeasible) is a SceneError naming the file and the place."""
    file = str(path)
    try:
        data = load_json(read_text(path))
    except InputError as exc:
        raise SceneError(exc.problems, file) from None
    return parse_scene(data, file, fleet_ids)


def scene_from_dict(data: Any, file: str = "<scene>", fleet_ids: Any = None) -> Scene:
    """Build and validate a Scene from parsed JSON; raises SceneError listing every problem.

    `fleet_ids`, when given, are the knowledge base's UAV ids that `uavs` must use."""
    try:
        check_plain(data, shared_ok=True)
    except InputError as exc:
        raise SceneError(exc.problems, file) from None
    return parse_scene(data, file, fleet_ids)


def load_scene(path: str | Path, fleet_ids: Any = None) -> Scene:
    """Read and validate a crf-scene/1 JSON file; raises SceneError (never a traceback)."""
    return read_scene_file(Path(path), fleet_ids)
