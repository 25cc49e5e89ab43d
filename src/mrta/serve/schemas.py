"""Request body schemas, for the OpenAPI document and the interactive docs only.

Bodies are parsed by :mod:`mrta.serve.requests` with the library's validation
(so that errors name the field in the library's words); these models only
describe them.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field

from mrta.solvers import DEFAULT_SOLVER

_EXAMPLE_INSTANCE = {
    "name": "two-tasks",
    "robots": [{"id": "r0", "start": [0.0, 0.0]}, {"id": "r1", "start": [5.0, 0.0]}],
    "tasks": [
        {"id": "t0", "pickup": [1.0, 2.0], "dropoff": [4.0, 6.0]},
        {"id": "t1", "pickup": [6.0, 1.0], "dropoff": [8.0, 9.0]},
    ],
}


class SolveBody(BaseModel):
    """Body of ``POST /solve`` and ``POST /jobs``."""

    instance: dict[str, Any] = Field(
        description="The instance JSON, as in instance files", examples=[_EXAMPLE_INSTANCE]
    )
    solver: str = Field(DEFAULT_SOLVER, description="Solver name (see GET /info)")
    objective: str | dict[str, float] = Field(
        "distance",
        description="What to minimise: distance, makespan, delivery, or weights such as "
        "'distance=1,makespan=0.5' or {'distance': 1, 'makespan': 0.5}",
    )
    time_limit: float | None = Field(
        None, description="Seconds for the solver (at most the server's cap; the cap if omitted)"
    )
    seed: int = Field(0, description="Seed of the solver's random generator")
    map: str | None = Field(
        None, description="Name of a server map to plan around its obstacles (GET /maps)"
    )
    params: dict[str, Any] = Field(default_factory=dict, description="Solver parameters by name")


class WaypointsBody(BaseModel):
    """Body of ``POST /waypoints``."""

    instance: dict[str, Any] = Field(description="The instance JSON")
    plan: dict[str, Any] = Field(description="A plan JSON (at least its 'routes')")
    map: str | None = Field(None, description="Name of a server map")


def request_body(model: type[BaseModel]) -> dict[str, Any]:
    """``openapi_extra`` describing a JSON request body of ``model``."""
    return {
        "requestBody": {
            "required": True,
            "content": {"application/json": {"schema": model.model_json_schema()}},
        }
    }


class TaskBody(BaseModel):
    """A task released into a live fleet (``POST /fleets/{id}/tasks``; a list also works)."""

    id: str | None = Field(None, description="Unique id (default c1, c2, ...)")
    pickup: list[float] = Field(description="[x, y] in metres", examples=[[2.0, 1.0]])
    dropoff: list[float] = Field(description="[x, y] in metres", examples=[[8.5, 13.5]])
    skills: list[str] = Field(default_factory=list, description="Skills a robot needs for it")
    pickup_service: float = Field(0.0, description="Seconds at the pickup")
    dropoff_service: float = Field(0.0, description="Seconds at the drop-off")


class FleetBody(BaseModel):
    """Body of ``POST /fleets``."""

    robots: list[dict[str, Any]] | None = Field(
        None, description="Robots as in instance files (default: the paper's three)"
    )
    tasks: list[dict[str, Any]] = Field(
        default_factory=list, description="Tasks released at time 0"
    )
    map: str | None = Field(
        None, description="A server map (default: the server's first map; null: no map)"
    )
    objective: str = Field("delivery", description="What re-planning minimises")
    policy: str = Field("replan", description="replan, insertion, nearest-idle or batch")
    speed: float = Field(10.0, description="Simulated seconds per wall-clock second")
    seed: int = Field(0, description="Seed of the re-planning solver")
    replan_budget: float = Field(0.2, description="Seconds of solver time per re-plan")


class FleetChange(BaseModel):
    """Body of ``PATCH /fleets/{id}``."""

    speed: float | None = Field(None, description="Simulated seconds per wall-clock second")
    running: bool | None = Field(None, description="Start (true) or pause (false)")
    objective: str | None = Field(None, description="What re-planning minimises from now on")
