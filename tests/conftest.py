"""Fixtures shared by every test package."""

import pytest

from knowledge_base.kb import load_kb


@pytest.fixture(scope="session")
def kb():
    """The built-in knowledge base (frozen; loading it once serves every test)."""
    return load_kb()
