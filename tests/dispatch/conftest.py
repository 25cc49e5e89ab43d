"""Fixtures and checks shared by the dispatch tests."""

from __future__ import annotations

import pytest

from mrta.dispatch.scenario import DynamicInstance, FleetEvent, stream_scenario


@pytest.fixture
def failing_stream() -> DynamicInstance:
    """3 robots at ~80 % load, 40-odd tasks, robot r1 down from 200 s to 400 s."""
    inst = stream_scenario(0.047, 850.0, seed=3)
    events = (FleetEvent(200.0, "r1", "fail"), FleetEvent(400.0, "r1", "recover"))
    return DynamicInstance(inst.problem, events)
