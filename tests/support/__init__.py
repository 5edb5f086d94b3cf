"""Helpers shared by the tests: builders of small plans and scenes, paths, a tiny model."""
