"""``mrta serve``: run the HTTP planning service and its web page."""

from __future__ import annotations

import argparse
import os
from typing import Any

from mrta.argtypes import int_at_least, non_negative_int, positive_float
from mrta.errors import MrtaError
from mrta.serve.config import TOKEN_ENV, ServeConfig

#: Store file of ``mrta serve`` when ``--db`` is not given (in the working directory).
DEFAULT_DB = "mrta-serve.db"

INSTALL_HINT = (
    'mrta serve needs the serve extra: pip install "mrta[serve]" (FastAPI, uvicorn, Swagger UI)'
)


def cmd_serve(args: argparse.Namespace) -> int:
    """``mrta serve``: load the maps, then serve until Ctrl-C."""
    try:
        import uvicorn

        from mrta.serve.app import create_app
    except ImportError:
        raise MrtaError(INSTALL_HINT) from None
    config = ServeConfig(
        host=args.host,
        port=args.port,
        maps=tuple(args.map or ["default"]),
        token=args.token if args.token is not None else os.environ.get(TOKEN_ENV) or None,
        max_tasks=args.max_tasks,
        max_robots=args.max_robots,
        max_body_bytes=args.max_body_bytes,
        max_time_limit=args.max_time_limit,
        workers=args.workers,
        max_queue=args.max_queue,
    )
    from mrta.serve.service import load_maps, warm_up
    from mrta.store import open_store

    maps = load_maps(config.maps)  # a bad map is refused before the store is touched
    store = open_store(args.db)
    try:
        app = create_app(config, maps, store)
        warm_up()
        where = f"http://{config.host}:{config.port}"
        print(
            f"mrta serve: {where}/ (page), {where}/docs (API); maps: {', '.join(app.state.maps)}; "
            + _store_line(app)
        )
        for job_id, why in app.state.jobs.not_restored:
            print(f"mrta serve: warning: job {job_id} kept in the store, not restored: {why}")
        if config.token is None and config.host not in ("127.0.0.1", "localhost", "::1"):
            print(f"mrta serve: warning: listening on {config.host} without a token (--token)")
        uvicorn.run(app, host=config.host, port=config.port, log_level="warning")
    finally:
        if store is not None:
            store.close()
    return 0


def _store_line(app: Any) -> str:
    """What the start-up line says of the store: its file and what was restored from it."""
    store = app.state.store
    if store is None:
        return "store: none (--db :memory:), nothing survives a stop"
    got = {**app.state.fleets.restored, **app.state.jobs.restored}
    migrated = (
        f", migrated from schema version {store.migrated_from}" if store.migrated_from else ""
    )
    return (
        f"store: {store.path} (restored {got['fleets']} fleets, {got['tasks']} tasks, "
        f"{got['jobs']} jobs of which {got['interrupted']} interrupted{migrated})"
    )


def register(sub: Any) -> None:
    """Add ``serve`` to the ``mrta`` subcommands."""
    p = sub.add_parser("serve", help="HTTP planning service and live web page of the fleet")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int_at_least(0), default=8000, help="port (default 8000)")
    p.add_argument(
        "--map",
        action="append",
        metavar="default|MAP.yaml",
        help="a map requests may name (repeatable; named 'default' or by the file's stem); "
        "the first is the page's map (default: the embedded warehouse)",
    )
    p.add_argument(
        "--token",
        default=None,
        help=f"bearer token required on every request (default: ${TOKEN_ENV}, else none)",
    )
    p.add_argument("--max-tasks", type=int_at_least(1), default=1000, metavar="N")
    p.add_argument("--max-robots", type=int_at_least(1), default=100, metavar="N")
    p.add_argument("--max-body-bytes", type=int_at_least(1), default=2 * 1024 * 1024, metavar="B")
    p.add_argument(
        "--max-time-limit",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="largest time_limit a request may ask for, in seconds (default 60)",
    )
    p.add_argument(
        "--workers", type=int_at_least(1), default=2, metavar="N", help="solves at once (default 2)"
    )
    p.add_argument(
        "--max-queue",
        type=non_negative_int,
        default=64,
        metavar="N",
        help="solves waiting for a worker before the server answers 503 (default 64)",
    )
    p.add_argument(
        "--db",
        default=DEFAULT_DB,
        metavar="PATH",
        help=f"SQLite file where fleets and jobs are kept and restored from (default "
        f"{DEFAULT_DB} in the working directory; :memory: for none)",
    )
    p.set_defaults(func=cmd_serve)
