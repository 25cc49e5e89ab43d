"""Shared fixtures and helpers for the mrta tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from mrta.problem import Problem, read_instance

DATA = Path(__file__).parent / "data"


@pytest.fixture
def data_dir() -> Path:
    """Folder of good and bad test inputs."""
    return DATA


@pytest.fixture
def paper5() -> Problem:
    """A hand-written 3-robot, 5-task instance with mixed speeds."""
    return read_instance(DATA / "good" / "paper5.json")
