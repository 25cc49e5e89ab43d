"""Probe a real ``mrta serve`` with hostile values, as a hostile client would.

Starts ``mrta serve`` on a free port of 127.0.0.1 and sends, for every
numeric option, every id or name and every integer query parameter of the
service, each value of its class: integers of 400 digits, 2**64, 1e308,
lone surrogates (``"\\ud800"``, sent as JSON escapes), digits of other
scripts (``²``, ``١٢``), 5000-digit and 300-character strings. After each
answer it asks ``GET /health``. The floors (issue 25): every probe is a
4xx JSON error whose detail names the field; no answer is a 500; ``/health``
is 200 after each. Prints one row per field and a summary (status 599: the
server closed the connection without an answer, or an accepted event stream
sent nothing for 10 s).

Usage::

    python benchmarks/serve_bad_inputs.py
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import httpx
from serve_load import free_port, start_server

SMALL = {
    "robots": [{"id": "r0", "start": [0.0, 0.0]}],
    "tasks": [{"id": "t0", "pickup": [1.0, 1.0], "dropoff": [2.0, 1.0]}],
}
NUMBERS = [10**400, -(10**400), 2**64, 1e308, -1e308, "\ud800", "²", "١٢", "1" * 5000]
NAMES = [10**400, "\ud800", "a\udfffb", "x" * 300, "1" * 5000]
QUERIES = ["²", "١٢", "1" * 5000, "9" * 19, "-1", "1e3", " 7", "0x10", "+3"]


def _solve(**extra: Any) -> dict[str, Any]:
    return {"instance": SMALL, "solver": "greedy", "time_limit": 1, **extra}


def _inst(**extra: Any) -> dict[str, Any]:
    return _solve(instance={**SMALL, **extra})


def _robot(**extra: Any) -> list[dict[str, Any]]:
    return [{"id": "r0", "start": [0.0, 0.0], **extra}]


def _task(**extra: Any) -> list[dict[str, Any]]:
    return [{"id": "t0", "pickup": [1.0, 1.0], "dropoff": [2.0, 1.0], **extra}]


Make = Callable[[Any], tuple[str, str, Any]]
BODY_PROBES: list[tuple[str, Make, str, list[Any]]] = [
    ("/solve time_limit", lambda v: ("POST", "/solve", _solve(time_limit=v)), "time_limit",
     NUMBERS),
    ("/jobs time_limit", lambda v: ("POST", "/jobs", _solve(time_limit=v)), "time_limit", NUMBERS),
    ("/solve seed", lambda v: ("POST", "/solve", _solve(seed=v)), "seed", NUMBERS),
    ("/solve params.ants", lambda v: ("POST", "/solve", _solve(solver="aco", params={"ants": v})),
     "'ants'", NUMBERS),
    ("/solve objective weight", lambda v: ("POST", "/solve", _solve(objective={"makespan": v})),
     "makespan", NUMBERS),
    ("instance robot speed", lambda v: ("POST", "/solve", _inst(robots=_robot(speed=v))), "speed",
     NUMBERS),
    ("instance task release", lambda v: ("POST", "/solve", _inst(tasks=_task(release=v))),
     "release", NUMBERS),
    ("POST /fleets speed", lambda v: ("POST", "/fleets", {"map": None, "speed": v}), "speed",
     NUMBERS),
    ("POST /fleets replan_budget",
     lambda v: ("POST", "/fleets", {"map": None, "replan_budget": v}), "replan_budget", NUMBERS),
    ("PATCH /fleets/{id} speed", lambda v: ("PATCH", "/fleets/{fleet}", {"speed": v}), "speed",
     NUMBERS),
    ("instance name", lambda v: ("POST", "/solve", _inst(name=v)), "name", NAMES),
    ("/jobs instance name", lambda v: ("POST", "/jobs", _inst(name=v)), "name", NAMES),
    ("instance robot id", lambda v: ("POST", "/solve", _inst(robots=_robot(id=v))), "id", NAMES),
    ("instance task id", lambda v: ("POST", "/solve", _inst(tasks=_task(id=v))), "id", NAMES),
    ("instance skill", lambda v: ("POST", "/solve", _inst(robots=_robot(skills=[v]))), "skill",
     NAMES),
    ("POST /fleets robot id",
     lambda v: ("POST", "/fleets", {"map": None, "robots": _robot(id=v)}), "id", NAMES),
    ("POST /fleets/{id}/tasks id", lambda v: ("POST", "/fleets/{fleet}/tasks", _task(id=v)[0]),
     "id", NAMES),
    ("/waypoints plan task", lambda v: ("POST", "/waypoints",
                                        {"instance": SMALL, "plan": {"routes": {"r0": [v]}}}),
     "task id", NAMES),
]  # fmt: skip
QUERY_PROBES = [
    ("/scenario?tasks=", "/scenario", "tasks"),
    ("/scenario?seed=", "/scenario", "seed"),
    ("/fleets/{id}/events?limit=", "/fleets/{fleet}/events", "limit"),
]


def main() -> None:
    """Run every probe and print one row per field."""
    port = free_port()
    proc = start_server(port, 2, 64)
    url = f"http://127.0.0.1:{port}"
    rows = []
    total = refused = named = errors_500 = health_bad = 0
    try:
        with httpx.Client(base_url=url, timeout=120) as http:
            fleet = http.post("/fleets", json={"map": None, "replan_budget": 0.05}).json()["id"]

            def record(name: str, answers: list[tuple[int, str]], word: str) -> None:
                nonlocal total, refused, named, errors_500, health_bad
                ok_4xx = sum(400 <= s < 500 for s, _ in answers)
                ok_named = sum(400 <= s < 500 and word in d for s, d in answers)
                total += len(answers)
                refused += ok_4xx
                named += ok_named
                errors_500 += sum(s >= 500 for s, _ in answers)
                statuses = sorted({s for s, _ in answers})
                rows.append((name, len(answers), statuses, ok_named, answers[0][1][:70]))

            def ask(method: str, path: str, **options: Any) -> tuple[int, str]:
                """Status and detail; 599 where the server closed the connection instead."""
                try:
                    r = http.request(method, path, **options)
                except httpx.TransportError as exc:
                    return 599, f"no answer: {exc}"
                if r.status_code < 400:
                    return r.status_code, ""
                try:
                    return r.status_code, str(r.json().get("detail", ""))
                except ValueError:
                    return r.status_code, r.text[:70]

            def health() -> None:
                nonlocal health_bad
                for _ in range(2):  # a connection the server closed is opened again once
                    try:
                        health_bad += http.get("/health").status_code != 200
                        return
                    except httpx.TransportError:
                        continue
                health_bad += 1

            for name, make, word, values in BODY_PROBES:
                answers = []
                for v in values:
                    method, path, body = make(v)
                    answers.append(
                        ask(
                            method,
                            path.format(fleet=fleet),
                            content=json.dumps(body).encode(),  # surrogates as \\ud800 escapes
                            headers={"Content-Type": "application/json"},
                        )
                    )
                    health()
                record(name, answers, word)
            for name, path, key in QUERY_PROBES:
                answers = []
                for v in QUERIES:
                    # 10 s: an event stream that was accepted sends a keep-alive only every 15 s
                    answers.append(
                        ask("GET", path.format(fleet=fleet), params={key: v}, timeout=10)
                    )
                    health()
                record(name, answers, key)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    print("| field | probes | statuses | 4xx naming the field | first detail |")
    print("|---|---:|---|---:|---|")
    for name, num, statuses, ok, first in rows:
        shown = first.replace("|", "\\|")
        print(f"| {name} | {num} | {', '.join(map(str, statuses))} | {ok} | {shown} |")
    print()
    print(
        f"{total} probes: {refused} answered 4xx, {named} naming the field, "
        f"{errors_500} answered 5xx; /health not 200 after {health_bad}"
    )
    if named != total or errors_500 or health_bad:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
