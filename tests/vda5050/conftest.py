"""Fixtures of the VDA 5050 tests: a real Mosquitto and a spy on ``uagv/#``."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from vda5050.harness import Spy

from mrta.vda5050.broker import Mosquitto, find_mosquitto


@pytest.fixture
def broker() -> Iterator[Mosquitto]:
    """A Mosquitto of our own on a free port (skipped, saying why, only where it is missing)."""
    if find_mosquitto() is None:
        pytest.skip("mosquitto is not installed (apt-get install mosquitto)")
    with Mosquitto() as b:
        yield b


@pytest.fixture
def spy(broker: Mosquitto) -> Iterator[Spy]:
    """The spy on the test's broker."""
    s = Spy(broker.url)
    yield s
    s.close()
