"""Settings of a server: where it listens, its maps and its limits."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mrta.errors import InputError

#: Environment variable holding the bearer token when ``--token`` is not given.
TOKEN_ENV = "MRTA_SERVE_TOKEN"


@dataclass(frozen=True)
class ServeConfig:
    """What ``mrta serve`` was started with.

    Parameters
    ----------
    host, port
        Where to listen (``127.0.0.1`` unless told otherwise).
    maps
        Map specs the server offers, as for ``--map``: ``"default"`` (the
        embedded warehouse) or a map YAML path. Requests name a map by its
        name (``"default"`` or the YAML file's stem), never by path. The first
        one is the web page's map.
    token
        Bearer token required on every request, or ``None`` for none.
    max_tasks, max_robots
        Largest instance accepted (413 beyond).
    max_body_bytes
        Largest request body accepted (413 beyond).
    max_time_limit
        Largest ``time_limit`` in seconds a request may ask for; also the
        limit of a solve that gives none.
    workers
        Solves running at once (threads).
    max_queue
        Solves (``/solve`` and jobs) waiting for a worker before the server
        answers 503.
    max_jobs
        Jobs kept (finished ones are forgotten oldest first beyond this).
    max_fleets
        Live fleets kept at once.
    max_fleet_mb
        Memory all live fleets on maps may hold in distance fields, in MB
        (one field per task, the size of the map's grid); idle fleets are
        forgotten to make room, and a fleet that cannot get it is refused (413).
    """

    host: str = "127.0.0.1"
    port: int = 8000
    maps: tuple[str, ...] = ("default",)
    token: str | None = field(default=None, repr=False)
    max_tasks: int = 1000
    max_robots: int = 100
    max_body_bytes: int = 2 * 1024 * 1024
    max_time_limit: float = 60.0
    workers: int = 2
    max_queue: int = 64
    max_jobs: int = 1000
    max_fleets: int = 16
    max_fleet_mb: int = 2048

    def __post_init__(self) -> None:
        for name in (
            "max_tasks",
            "max_robots",
            "max_body_bytes",
            "workers",
            "max_jobs",
            "max_fleet_mb",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("max_queue", "max_fleets"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise InputError(f"{name} must be an integer >= 0, got {value!r}")
        port = self.port
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise InputError(f"port must be an integer in 0..65535, got {port!r}")
        limit = self.max_time_limit
        if (
            isinstance(limit, bool)
            or not isinstance(limit, (int, float))
            or not math.isfinite(limit)
            or limit <= 0
        ):
            raise InputError(f"max_time_limit must be a positive number of seconds, got {limit!r}")
        if isinstance(self.maps, str):  # a string would be read as one map per character
            raise InputError(f"maps must be a sequence of map specs, got the string {self.maps!r}")
        if not self.maps:
            raise InputError("a server needs at least one map (e.g. 'default')")
        if self.token is not None and (not isinstance(self.token, str) or not self.token.strip()):
            raise InputError("the token must be a non-empty string")
