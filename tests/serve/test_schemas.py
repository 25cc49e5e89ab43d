"""Body schemas: they name the fields the service reads, and their defaults mean what they say."""

from __future__ import annotations

import re
import warnings
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import BaseModel

from mrta.errors import MrtaWarning
from mrta.problem import problem_from_dict
from mrta.serve.config import ServeConfig
from mrta.serve.errors import RequestError
from mrta.serve.fleet import FLEET_FIELDS, TASK_FIELDS, FleetStore, parse_task
from mrta.serve.requests import SOLVE_FIELDS, parse_solve_request
from mrta.serve.schemas import (
    FleetBody,
    FleetChange,
    SolveBody,
    TaskBody,
    WaypointsBody,
    request_body,
)
from mrta.serve.service import ServerMap

CONFIG = ServeConfig(max_time_limit=10.0)
EXAMPLE = SolveBody.model_fields["instance"].examples[0]


def allowed_fields(detail: str) -> list[str]:
    """The fields a check_fields refusal lists as expected."""
    match = re.search(r"expected some of (.*)$", detail)
    assert match is not None, detail
    return match.group(1).split(", ")


@pytest.mark.parametrize("model", [SolveBody, WaypointsBody, FleetBody, TaskBody, FleetChange])
def test_request_body_documents_the_model(model: type[BaseModel]) -> None:
    """The OpenAPI extra is a required JSON body of the model's schema."""
    body = request_body(model)["requestBody"]
    assert body["required"] is True
    assert body["content"]["application/json"]["schema"] == model.model_json_schema()


def test_the_solve_schema_is_what_the_parser_reads() -> None:
    """SolveBody names the solve fields in order; its defaults, sent, mean leaving them out."""
    assert tuple(SolveBody.model_fields) == SOLVE_FIELDS
    explicit = SolveBody(instance=EXAMPLE).model_dump()
    assert parse_solve_request(explicit, CONFIG, ("default",)) == parse_solve_request(
        {"instance": EXAMPLE}, CONFIG, ("default",)
    )


def test_the_example_instance_is_valid() -> None:
    """The example shown in the API docs reads without a warning, as an instance and a body."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", MrtaWarning)
        problem = problem_from_dict(EXAMPLE)
    assert (problem.num_robots, problem.num_tasks) == (2, 2)
    assert parse_solve_request({"instance": EXAMPLE}, CONFIG, ()).warnings == ()


def test_the_waypoints_schema_is_what_the_endpoint_reads(client: TestClient) -> None:
    """WaypointsBody names exactly the fields /waypoints accepts."""
    r = client.post("/waypoints", json={"instance": EXAMPLE, "plan": {}, "plans": 1})
    assert r.status_code == 422
    assert allowed_fields(r.json()["detail"]) == list(WaypointsBody.model_fields)


@pytest.fixture
def store(server_maps: dict[str, ServerMap]) -> FleetStore:
    """Fleets on the default map."""
    return FleetStore(server_maps, CONFIG)


def test_the_fleet_schemas_are_what_the_fleet_reads(store: FleetStore) -> None:
    """FleetBody, TaskBody and FleetChange name the fields a fleet accepts."""
    assert tuple(FleetBody.model_fields) == FLEET_FIELDS
    assert tuple(TaskBody.model_fields) == TASK_FIELDS
    fleet = store.create({"map": None})
    with pytest.raises(RequestError) as info:
        fleet.configure({"paused": True})
    assert allowed_fields(info.value.detail) == list(FleetChange.model_fields)


def test_fleet_defaults_sent_mean_leaving_them_out(store: FleetStore) -> None:
    """A fleet body of FleetBody's defaults makes the same fleet as an empty one.

    ``map`` is left out of both: omitted it is the server's first map, null no map.
    """
    explicit = store.create(FleetBody().model_dump(exclude={"map"})).state()
    implicit = store.create({}).state()
    for key in ("robots", "map", "objective", "policy", "speed", "running", "time", "tasks"):
        assert explicit[key] == implicit[key], key


def test_task_defaults_sent_mean_leaving_them_out() -> None:
    """A task of TaskBody's defaults is the task given with only its points."""
    points = {"pickup": [2.0, 1.0], "dropoff": [8.5, 13.5]}
    explicit = parse_task(TaskBody(**points).model_dump(), "c7")
    assert explicit == parse_task(points, "c7") and explicit.id == "c7"


def test_a_change_of_defaults_changes_nothing(store: FleetStore) -> None:
    """PATCH with FleetChange's defaults (all null) leaves speed, clock and objective alone."""
    fleet = store.create({"map": None, "speed": 25, "objective": "makespan"})
    before = fleet.state()
    after = fleet.configure(FleetChange().model_dump())
    for key in ("speed", "running", "objective", "policy", "time"):
        assert after[key] == before[key], key


def test_the_task_example_lies_in_the_default_maps_free_space(
    server_maps: dict[str, ServerMap],
) -> None:
    """The pickup and drop-off shown in the API docs can be released on the default map."""
    space = server_maps["default"].space
    for name in ("pickup", "dropoff"):
        point: Any = TaskBody.model_fields[name].examples[0]
        space.check_point(tuple(point), name)  # raises if inside a wall
