"""Dynamic instances: reading, writing, checking, and the Poisson stream."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrta.dispatch.scenario import (
    dynamic_from_dict,
    dynamic_to_dict,
    read_dynamic,
    stream_scenario,
    write_dynamic,
)
from mrta.errors import InputError
from mrta.maps import default_map


def _doc(**extra: object) -> dict[str, object]:
    doc: dict[str, object] = {
        "robots": [{"id": "r0", "start": [0, 0]}, {"id": "r1", "start": [1, 0]}],
        "tasks": [
            {"id": "t0", "pickup": [1, 1], "dropoff": [2, 2], "release": 5},
            {"id": "t1", "pickup": [3, 1], "dropoff": [2, 0]},
        ],
    }
    doc.update(extra)
    return doc


def test_round_trip(tmp_path: Path) -> None:
    """Releases and events survive a write and a read."""
    inst = stream_scenario(0.05, 300, seed=1, failures=2, downtime=50)
    path = tmp_path / "s.json"
    write_dynamic(inst, path)
    back = read_dynamic(path)
    assert back.releases == inst.releases
    assert back.events == inst.events
    assert dynamic_to_dict(back) == dynamic_to_dict(inst)


def test_plain_instance_releases_everything_at_zero() -> None:
    """Without 'release' a task is released at 0; events default to none."""
    inst = dynamic_from_dict(_doc())
    assert inst.releases == {"t0": 5.0, "t1": 0.0}
    assert [t.id for t in inst.release_order()] == ["t1", "t0"]
    assert inst.events == ()


@pytest.mark.parametrize(
    ("events", "message"),
    [
        ([{"time": 3, "robot": "zz", "type": "fail"}], "unknown robot 'zz'"),
        ([{"time": 3, "robot": "r0", "type": "explode"}], "type must be 'fail' or 'recover'"),
        ([{"time": -1, "robot": "r0", "type": "fail"}], "must be a finite number of seconds >= 0"),
        ([{"time": 3, "robot": "r0", "type": "recover"}], "has not failed"),
        (
            [
                {"time": 3, "robot": "r0", "type": "fail"},
                {"time": 4, "robot": "r0", "type": "fail"},
            ],
            "has failed already",
        ),
        ([{"time": 3, "robot": "r0"}], "missing field 'type'"),
        ([{"time": 3, "robot": "r0", "type": "fail", "why": 1}], "unknown key"),
        ({"time": 3}, "'events' must be a list"),
    ],
)
def test_bad_events(events: object, message: str) -> None:
    """A bad event list is refused with a one-line message naming the event."""
    with pytest.raises(InputError, match=message):
        dynamic_from_dict(_doc(events=events))


def test_bad_release() -> None:
    """A release time must be a number >= 0."""
    doc = _doc()
    doc["tasks"][0]["release"] = "soon"  # type: ignore[index]
    with pytest.raises(InputError, match="task 't0': release must be a number"):
        dynamic_from_dict(doc)


def test_stream_is_poisson_at_the_rate() -> None:
    """Arrivals in [0, duration) at about rate * duration, same seed same stream."""
    a = stream_scenario(0.1, 5000, seed=3)
    b = stream_scenario(0.1, 5000, seed=3)
    assert dynamic_to_dict(a) == dynamic_to_dict(b)
    times = np.array(sorted(a.releases.values()))
    assert times[0] >= 0 and times[-1] < 5000
    assert abs(len(times) - 500) < 4 * np.sqrt(500)
    gaps = np.diff(times)
    assert gaps.std() / gaps.mean() == pytest.approx(1.0, abs=0.15)  # exponential gaps


def test_stream_on_a_map_stays_in_free_space() -> None:
    """On a map every start, pickup and drop-off is free; failures recover after downtime."""
    space = default_map().inflate()
    inst = stream_scenario(0.05, 400, seed=2, num_robots=10, grid=space, failures=2, downtime=30)
    pts = np.vstack([inst.problem.starts(), inst.problem.pickups(), inst.problem.dropoffs()])
    assert space.free_mask(pts).all()
    assert inst.problem.num_robots == 10
    fails = [e for e in inst.events if e.type == "fail"]
    assert len(fails) == 2 and len({e.robot for e in fails}) == 2
    for f in fails:
        rec = next(e for e in inst.events if e.type == "recover" and e.robot == f.robot)
        assert rec.time == pytest.approx(f.time + 30)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"rate": 0.0}, "rate must be a positive number"),
        ({"duration": -1.0}, "duration must be a positive number"),
        ({"failures": 4}, "failures must lie in 0..3"),
    ],
)
def test_stream_bad_arguments(kwargs: dict[str, float], message: str) -> None:
    """Bad stream settings raise InputError."""
    args = {"rate": 0.1, "duration": 100.0, **kwargs}
    with pytest.raises(InputError, match=message):
        stream_scenario(args.pop("rate"), args.pop("duration"), 0, **args)  # type: ignore[arg-type]


def test_file_with_duplicate_release_key(tmp_path: Path) -> None:
    """JSON files go through the common reader (duplicate keys are refused)."""
    path = tmp_path / "bad.json"
    path.write_text('{"robots": [], "robots": []}')
    with pytest.raises(InputError, match="appears twice"):
        read_dynamic(path)
