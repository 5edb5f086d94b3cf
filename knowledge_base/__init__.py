"""The world model: scenes (crf-scene/1), their geometry and generator, and the knowledge base."""

from knowledge_base.kb import FleetError, KBError, KnowledgeBase, fleet_names, load_kb
from knowledge_base.scene import Scene, SceneError, scene_to_json
from knowledge_base.scene_io import load_scene, scene_from_dict

__all__ = [
    "FleetError",
    "KBError",
    "KnowledgeBase",
    "Scene",
    "SceneError",
    "fleet_names",
    "load_kb",
    "load_scene",
    "scene_from_dict",
    "scene_to_json",
]
