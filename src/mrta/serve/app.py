"""The FastAPI application of ``mrta serve``.

Endpoints parse, call the library and format; see ``docs/serve.md`` for the
API. Every error is JSON ``{"error", "detail"}`` with its status.
"""

from __future__ import annotations

import asyncio
import hmac
import json
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, quote, unquote

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles
from starlette.datastructures import Headers, MutableHeaders
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from swagger_ui_bundle import swagger_ui_path

from mrta import __version__
from mrta.dispatch import POLICIES
from mrta.generate import paper_scenario
from mrta.objectives import COMPONENTS
from mrta.paths import plan_waypoints
from mrta.plan import plan_from_dict
from mrta.problem import problem_to_dict
from mrta.serve.config import ServeConfig
from mrta.serve.errors import RequestError, invalid, not_found, too_large, unauthorized
from mrta.serve.fleet import FleetStore, LiveFleet
from mrta.serve.requests import (
    check_fields,
    json_object,
    library_errors,
    parse_json,
    parse_map_name,
    parse_problem,
    parse_solve_request,
)
from mrta.serve.schemas import (
    FleetBody,
    FleetChange,
    SolveBody,
    TaskBody,
    WaypointsBody,
    request_body,
)
from mrta.serve.service import JobStore, ServerMap, SolvePool, load_maps, run_solve
from mrta.solvers import DEFAULT_SOLVER, SOLVERS
from mrta.store import Store

STATIC = Path(__file__).parent / "static"
TOKEN_COOKIE = "mrta_token"


class TokenGuard:
    """ASGI middleware: every request needs the bearer token when one is set.

    The token may come as ``Authorization: Bearer T`` (API clients), as the
    ``token`` query parameter (a person opening ``/?token=T`` in a browser,
    which then gets it as an HttpOnly, same-site cookie) or as that cookie
    (the page's own requests, its event stream and the API docs).
    """

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Pass a request on when its token matches (or no token is set); else answer 401."""
        if scope["type"] != "http" or self.token is None:
            await self.app(scope, receive, send)
            return
        given, from_query = _token_of(scope)
        if given is None or not hmac.compare_digest(given.encode(), self.token.encode()):
            err = unauthorized(
                "this server needs its bearer token: send 'Authorization: Bearer TOKEN' "
                "(a browser may open /?token=TOKEN)"
                if given is None
                else "the bearer token is wrong"
            )
            await _error_response(err)(scope, receive, send)
            return
        if not from_query:
            await self.app(scope, receive, send)
            return
        cookie = f"{TOKEN_COOKIE}={quote(self.token)}; HttpOnly; SameSite=Strict; Path=/"

        async def send_with_cookie(message: Message) -> None:
            if message["type"] == "http.response.start":
                MutableHeaders(scope=message).append("set-cookie", cookie)
            await send(message)

        await self.app(scope, receive, send_with_cookie)


def _token_of(scope: Scope) -> tuple[str | None, bool]:
    """The token a request carries, and whether it came in the query string."""
    headers = Headers(scope=scope)
    auth = headers.get("authorization", "")
    scheme, _, value = auth.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip(), False
    query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
    if query.get("token"):
        return query["token"][0], True
    for part in headers.get("cookie", "").split(";"):
        name, _, value = part.strip().partition("=")
        if name == TOKEN_COOKIE and value:
            return unquote(value), False
    return None, False


def _error_response(err: RequestError) -> JSONResponse:
    return JSONResponse(err.body(), status_code=err.status, headers=err.headers)


_STATUS_CODES = {
    400: "bad_request",
    401: "unauthorized",
    404: "not_found",
    405: "method_not_allowed",
    413: "too_large",
    422: "invalid_input",
}


async def read_body(request: Request, limit: int) -> Any:
    """The JSON body, read no further than ``limit`` bytes (413 beyond)."""
    length = request.headers.get("content-length", "")
    if length.isdigit() and int(length) > limit:
        raise too_large(f"request body of {length} bytes exceeds this server's {limit} bytes")
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > limit:
            raise too_large(f"request body exceeds this server's {limit} bytes")
    return parse_json(bytes(body), limit)


def _warnings_header(notes: tuple[str, ...] | list[str]) -> dict[str, str]:
    """``X-Mrta-Warnings``: what the library warned about, as a JSON list (ASCII)."""
    return {"X-Mrta-Warnings": json.dumps(list(notes))} if notes else {}


#: Wall-clock seconds between two steps of the running shifts.
CLOCK_TICK_S = 0.1


async def _run_clock(fleets: FleetStore) -> None:
    """Step every running shift about ten times a second, in a thread each."""
    while True:
        await asyncio.sleep(CLOCK_TICK_S)
        for fleet in fleets.running():
            await asyncio.to_thread(fleet.step)


async def _event_stream(
    fleet: LiveFleet, request: Request, limit: int | None
) -> AsyncIterator[str]:
    """SSE: the fleet's state at each change; a comment every 15 s keeps proxies open."""
    fleet.subscribers += 1
    try:
        last, sent, quiet = -1, 0, 0.0
        while limit is None or sent < limit:
            if fleet.version != last:
                last = fleet.version
                state = await asyncio.to_thread(fleet.state)
                yield f"id: {last}\nevent: state\ndata: {json.dumps(state)}\n\n"
                sent, quiet = sent + 1, 0.0
            elif quiet >= 15:
                yield ": keep-alive\n\n"
                quiet = 0.0
            if await request.is_disconnected():
                return
            await asyncio.sleep(CLOCK_TICK_S)
            quiet += CLOCK_TICK_S
    finally:
        fleet.subscribers -= 1


def create_app(
    config: ServeConfig | None = None,
    maps: dict[str, ServerMap] | None = None,
    store: Store | None = None,
) -> FastAPI:
    """Build the application for ``config``.

    Parameters
    ----------
    config
        Server settings (defaults: :class:`~mrta.serve.config.ServeConfig`).
    maps
        Maps already loaded for ``config.maps`` (loaded here if not given).
    store
        Where fleets and jobs are committed before each answer, and from
        which they are restored here (``None``: kept in memory only). The
        caller closes it.

    Raises
    ------
    InputError
        If a map of ``config`` cannot be read.
    StoreError
        If a fleet of ``store`` cannot be restored.
    """
    config = config or ServeConfig()
    maps = maps if maps is not None else load_maps(config.maps)
    map_names = tuple(maps)
    pool = SolvePool(config.workers, config.max_queue)
    jobs = JobStore(pool, maps, config.max_jobs, store)
    fleets = FleetStore(maps, config, store)
    fleets.restore()
    jobs.restore(config, map_names)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        clock = asyncio.create_task(_run_clock(fleets))
        try:
            yield
        finally:
            clock.cancel()
            jobs.cancel_all()  # running solves stop at their next budget check
            pool.shutdown()

    app = FastAPI(
        title="mrta",
        version=__version__,
        summary="Plan fleets of pickup-and-delivery robots over HTTP.",
        description=(
            "Send an instance, get a plan (`POST /solve`, or asynchronously `POST /jobs`). "
            'Errors are JSON `{"error", "detail"}`. See docs/serve.md.'
        ),
        lifespan=lifespan,
        docs_url=None,  # served below from the packaged Swagger UI: no CDN needed
        redoc_url=None,
    )
    app.add_middleware(TokenGuard, token=config.token)
    app.state.config = config
    app.state.pool = pool
    app.state.jobs = jobs
    app.state.maps = maps
    app.state.fleets = fleets
    app.state.store = store

    @app.exception_handler(RequestError)
    async def on_request_error(request: Request, exc: RequestError) -> Response:
        return _error_response(exc)

    @app.exception_handler(StarletteHTTPException)
    async def on_http_error(request: Request, exc: StarletteHTTPException) -> Response:
        code = _STATUS_CODES.get(exc.status_code, "error")
        detail = exc.detail
        if exc.status_code == 404:
            detail = f"no such endpoint: {request.method} {request.url.path}"
        elif exc.status_code == 405:
            detail = f"{request.method} is not allowed on {request.url.path}"
        return JSONResponse(
            {"error": code, "detail": str(detail)},
            status_code=exc.status_code,
            headers=getattr(exc, "headers", None),
        )

    @app.exception_handler(RequestValidationError)
    async def on_validation_error(request: Request, exc: RequestValidationError) -> Response:
        first = exc.errors()[0] if exc.errors() else {"loc": (), "msg": "invalid request"}
        where = ".".join(str(p) for p in first.get("loc", ()))
        return _error_response(invalid(f"{where}: {first.get('msg')}"))

    @app.exception_handler(Exception)
    async def on_unexpected(request: Request, exc: Exception) -> Response:
        return JSONResponse(
            {"error": "internal_error", "detail": f"{type(exc).__name__}: {exc}"},
            status_code=500,
        )

    async def in_pool(fn: Callable[[], Any]) -> Any:
        return await asyncio.wrap_future(pool.submit(fn))

    # --- service --------------------------------------------------------------------

    @app.get("/health", tags=["service"], summary="Liveness and load")
    async def health() -> dict[str, Any]:
        """``ok`` while the server answers, with its solver load, job counts and store."""
        return {
            "status": "ok",
            "version": __version__,
            **pool.load(),
            "jobs": jobs.counts(),
            "fleets": len(fleets),
            "store": None if store is None else str(store.path),
            "restored": {**fleets.restored, **jobs.restored},
        }

    @app.get("/info", tags=["service"], summary="Solvers, maps and limits of this server")
    async def info() -> dict[str, Any]:
        """What a client may ask for."""
        return {
            "version": __version__,
            "solvers": list(SOLVERS),
            "default_solver": DEFAULT_SOLVER,
            "objectives": list(COMPONENTS),
            "policies": list(POLICIES),
            "maps": [m.info() for m in maps.values()],
            "limits": {
                "max_tasks": config.max_tasks,
                "max_robots": config.max_robots,
                "max_body_bytes": config.max_body_bytes,
                "max_time_limit": config.max_time_limit,
                "workers": config.workers,
                "max_queue": config.max_queue,
            },
        }

    # --- maps -----------------------------------------------------------------------

    @app.get("/maps", tags=["maps"], summary="The maps this server offers")
    async def list_maps() -> list[dict[str, Any]]:
        """Name, bounds (x0, x1, y0, y1 in metres) and picture of every map."""
        return [m.info() for m in maps.values()]

    @app.get(
        "/maps/{name}.png",
        tags=["maps"],
        summary="Picture of a map",
        response_class=Response,
        responses={200: {"content": {"image/png": {}}}},
    )
    async def map_image(name: str) -> Response:
        """The map north up, one pixel per cell: walls dark, free space transparent."""
        if name not in maps:
            raise not_found(f"unknown map {name!r}; this server offers: {', '.join(map_names)}")
        return Response(maps[name].png, media_type="image/png")

    @app.get("/scenario", tags=["maps"], summary="A paper-style instance to try")
    async def scenario(request: Request) -> dict[str, Any]:
        """The paper's scenario (3 robots, ``tasks`` tasks, ``seed``), on a map's free space.

        Query parameters: ``tasks`` (default 10), ``seed`` (default 0), ``map``
        (a server map; omitted: uniform in 10 m x 15 m).
        """
        q = request.query_params
        check_fields(q, ("tasks", "seed", "map", "token"), "query")
        counts = {}
        for key, default in (("tasks", 10), ("seed", 0)):
            text = q.get(key, str(default))
            if not text.isdigit():
                raise invalid(f"{key} must be an integer >= 0, got {text!r}")
            counts[key] = int(text)
        if counts["tasks"] > config.max_tasks:
            raise too_large(f"tasks {counts['tasks']} exceeds this server's {config.max_tasks}")
        name = parse_map_name(q.get("map"), map_names)
        space = None if name is None else maps[name].space
        with library_errors():
            problem = paper_scenario(counts["tasks"], counts["seed"], space)
        return problem_to_dict(problem)

    # --- planning -------------------------------------------------------------------

    @app.post(
        "/solve",
        tags=["planning"],
        summary="Plan an instance and return the plan",
        openapi_extra=request_body(SolveBody),
    )
    async def post_solve(request: Request) -> Response:
        """Plan the instance; the answer is the plan JSON exactly as ``mrta solve --out`` writes it.

        Waits for a worker when all are busy; 503 when the queue is full too.
        What the library warned about (e.g. unknown keys) is in the
        ``X-Mrta-Warnings`` header.
        """
        req = parse_solve_request(
            await read_body(request, config.max_body_bytes), config, map_names
        )
        plan = await in_pool(lambda: run_solve(req, maps))
        return JSONResponse(plan, headers=_warnings_header(req.warnings))

    @app.post(
        "/waypoints",
        tags=["planning"],
        summary="The points each robot drives through for a plan",
        openapi_extra=request_body(WaypointsBody),
    )
    async def post_waypoints(request: Request) -> dict[str, Any]:
        """Start, pickups, drop-offs and (on a map) ``via`` points around obstacles."""
        body = json_object(await read_body(request, config.max_body_bytes))
        check_fields(body, ("instance", "plan", "map"), "request")
        for key in ("instance", "plan"):
            if key not in body:
                raise invalid(f"request: missing field {key!r}")
        name = parse_map_name(body.get("map"), map_names)
        problem, _ = parse_problem(body["instance"], config)
        with library_errors():
            plan = plan_from_dict(body["plan"])
        space = None if name is None else maps[name].space

        def compute() -> dict[str, Any]:
            with library_errors():
                points = plan_waypoints(problem, plan, space)
            return {
                "routes": {
                    rid: [{"x": w.x, "y": w.y, "kind": w.kind, "task": w.task} for w in pts]
                    for rid, pts in points.items()
                }
            }

        result: dict[str, Any] = await in_pool(compute)
        return result

    # --- jobs -----------------------------------------------------------------------

    @app.post(
        "/jobs",
        tags=["jobs"],
        status_code=202,
        summary="Start a solve in the background",
        openapi_extra=request_body(SolveBody),
    )
    async def post_job(request: Request) -> Response:
        """Queue a solve (same body as ``POST /solve``); poll ``GET /jobs/{id}``."""
        req = parse_solve_request(
            await read_body(request, config.max_body_bytes), config, map_names
        )
        job = await asyncio.to_thread(jobs.submit, req)
        return JSONResponse(
            job.to_dict(),
            status_code=202,
            headers={"Location": f"/jobs/{job.id}", **_warnings_header(req.warnings)},
        )

    @app.get("/jobs/{job_id}", tags=["jobs"], summary="Status, progress and plan of a job")
    async def get_job(job_id: str) -> dict[str, Any]:
        """``status`` is queued, running, done, failed or cancelled; ``result`` the plan JSON."""
        return jobs.get(job_id).to_dict()

    @app.post(
        "/jobs/{job_id}/rerun",
        tags=["jobs"],
        status_code=202,
        summary="Run an interrupted job again",
    )
    async def rerun_job(job_id: str) -> Response:
        """A job the server's stop interrupted is queued again under its id (409 otherwise)."""
        job = await asyncio.to_thread(jobs.rerun, job_id)
        return JSONResponse(job.to_dict(), status_code=202, headers={"Location": f"/jobs/{job_id}"})

    @app.delete("/jobs/{job_id}", tags=["jobs"], summary="Cancel a job")
    async def delete_job(job_id: str) -> dict[str, Any]:
        """A queued job never runs; a running one stops and keeps its best plan so far."""
        return (await asyncio.to_thread(jobs.cancel, job_id)).to_dict()

    # --- live fleets -----------------------------------------------------------------

    def fleet_of(fleet_id: str) -> LiveFleet:
        return fleets.get(fleet_id)

    @app.post(
        "/fleets",
        tags=["fleets"],
        status_code=201,
        summary="Create a live fleet (a simulated shift, paused)",
        openapi_extra=request_body(FleetBody),
    )
    async def post_fleet(request: Request) -> Response:
        """Robots (default: the paper's three), map, objective, policy, speed; ``tasks`` at 0 s."""
        body = json_object(await read_body(request, config.max_body_bytes))
        fleet = await asyncio.to_thread(fleets.create, body)
        return JSONResponse(
            fleet.state(), status_code=201, headers={"Location": f"/fleets/{fleet.id}"}
        )

    @app.get("/fleets/{fleet_id}", tags=["fleets"], summary="State and plan of a fleet")
    async def get_fleet(fleet_id: str) -> dict[str, Any]:
        """Robots, tasks (with planned ``eta_*`` and done ``pickup_s``/``dropoff_s``), paths."""
        return await asyncio.to_thread(fleet_of(fleet_id).state)

    @app.patch(
        "/fleets/{fleet_id}",
        tags=["fleets"],
        summary="Change speed, running or objective",
        openapi_extra=request_body(FleetChange),
    )
    async def patch_fleet(fleet_id: str, request: Request) -> dict[str, Any]:
        """A new ``objective`` re-plans the fleet's open tasks at once."""
        body = json_object(await read_body(request, config.max_body_bytes))
        fleet = fleet_of(fleet_id)
        return await asyncio.to_thread(fleet.configure, body)

    @app.delete("/fleets/{fleet_id}", tags=["fleets"], summary="Forget a fleet")
    async def delete_fleet(fleet_id: str) -> dict[str, Any]:
        """The fleet stops and is forgotten."""
        await asyncio.to_thread(fleets.delete, fleet_id)
        return {"deleted": fleet_id}

    @app.post("/fleets/{fleet_id}/start", tags=["fleets"], summary="Start the shift clock")
    async def start_fleet(fleet_id: str) -> dict[str, Any]:
        """Simulated time runs at ``speed`` seconds per second; robots drive."""
        fleet = fleet_of(fleet_id)
        return await asyncio.to_thread(fleet.configure, {"running": True})

    @app.post("/fleets/{fleet_id}/pause", tags=["fleets"], summary="Pause the shift clock")
    async def pause_fleet(fleet_id: str) -> dict[str, Any]:
        """Robots stand where they are until started again."""
        fleet = fleet_of(fleet_id)
        return await asyncio.to_thread(fleet.configure, {"running": False})

    @app.post(
        "/fleets/{fleet_id}/tasks",
        tags=["fleets"],
        status_code=201,
        summary="Release tasks now",
        openapi_extra=request_body(TaskBody),
    )
    async def post_tasks(fleet_id: str, request: Request) -> Response:
        """One task object, or a list of them; ``id`` is optional (``c1``, ``c2``, ...)."""
        body = await read_body(request, config.max_body_bytes)
        tasks = body if isinstance(body, list) else [json_object(body, "a task")]
        fleet = fleet_of(fleet_id)
        result = await asyncio.to_thread(fleet.release, tasks)
        return JSONResponse(result, status_code=201)

    @app.post(
        "/fleets/{fleet_id}/robots/{robot_id}/fail",
        tags=["fleets"],
        summary="A robot fails where it is",
    )
    async def fail_robot(fleet_id: str, robot_id: str) -> dict[str, Any]:
        """Its queued tasks, and an item it carries (put down there), go to the others."""
        fleet = fleet_of(fleet_id)
        return await asyncio.to_thread(fleet.fail, robot_id)

    @app.post(
        "/fleets/{fleet_id}/robots/{robot_id}/recover",
        tags=["fleets"],
        summary="A failed robot works again",
    )
    async def recover_robot(fleet_id: str, robot_id: str) -> dict[str, Any]:
        """It is planned again from where it stopped."""
        fleet = fleet_of(fleet_id)
        return await asyncio.to_thread(fleet.recover, robot_id)

    @app.get(
        "/fleets/{fleet_id}/events",
        tags=["fleets"],
        summary="Server-Sent Events: the fleet's state whenever it changes",
        response_class=StreamingResponse,
        responses={200: {"content": {"text/event-stream": {}}}},
    )
    async def fleet_events(fleet_id: str, request: Request) -> StreamingResponse:
        """``event: state`` with the JSON of ``GET /fleets/{id}``, about ten a second while
        the shift runs. ``?limit=N`` ends the stream after N events.
        """
        fleet = fleet_of(fleet_id)
        text = request.query_params.get("limit")
        if text is not None and not text.isdigit():
            raise invalid(f"limit must be an integer >= 0, got {text!r}")
        limit = None if text is None else int(text)
        return StreamingResponse(
            _event_stream(fleet, request, limit),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )

    # --- the page and the API docs ---------------------------------------------------

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.mount("/docs-assets", StaticFiles(directory=swagger_ui_path), name="docs-assets")

    @app.get("/docs", include_in_schema=False)
    async def docs() -> Response:
        return get_swagger_ui_html(
            openapi_url="/openapi.json",
            title="mrta API",
            swagger_js_url="/docs-assets/swagger-ui-bundle.js",
            swagger_css_url="/docs-assets/swagger-ui.css",
            swagger_favicon_url="/docs-assets/favicon-32x32.png",
        )

    @app.get("/", include_in_schema=False)
    async def page() -> FileResponse:
        return FileResponse(STATIC / "index.html", media_type="text/html")

    return app
