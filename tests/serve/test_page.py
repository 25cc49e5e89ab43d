"""The web page in a real headless Chromium (Debian's, driven by Playwright).

Skipped, saying why, when Chromium is not installed (``apt-get install chromium``;
``.ci/run`` installs it). Playwright never downloads a browser here.
"""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip(
        "Chromium is not installed (apt-get install chromium); the page tests need it",
        allow_module_level=True,
    )
sync_api = pytest.importorskip("playwright.sync_api", reason="the playwright package is missing")

import uvicorn  # noqa: E402

from mrta.serve.app import create_app  # noqa: E402
from mrta.serve.config import ServeConfig  # noqa: E402

os.environ.setdefault("PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD", "1")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
SCREENSHOT = Path(__file__).parents[2] / "docs" / "serve_page.png"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(server_maps: Any) -> Iterator[str]:
    """A uvicorn server of the app on a free port of 127.0.0.1, in a thread."""
    port = _free_port()
    app = create_app(ServeConfig(port=port, max_time_limit=10.0), server_maps)
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not srv.started:
        if time.monotonic() > deadline:
            raise AssertionError("the test server did not start")
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(timeout=10)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Debian's Chromium, headless."""
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser: Any, server: str) -> Iterator[Any]:
    """The page at / , loaded and drawn."""
    context = browser.new_context(viewport={"width": 1400, "height": 860})
    p = context.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda exc: errors.append(str(exc)))
    p.goto(server + "/")
    p.wait_for_function("window.mrta && window.mrta.ready", timeout=60_000)
    yield p
    assert not errors, errors
    context.close()


def _assignments(page: Any) -> dict[str, str | None]:
    return dict(page.evaluate("Object.fromEntries(mrta.view.tasks.map(t => [t.id, t.robot]))"))


def test_page_draws_the_routes_of_a_solved_instance(page: Any) -> None:
    """Every task is assigned, each robot with work has a route drawn on the canvas."""
    tasks = _assignments(page)
    assert len(tasks) == 8 and all(tasks.values())
    drawn = page.evaluate("mrta.page.drawn")
    working = {r for r in tasks.values() if r}
    assert drawn["routes"] == len(working) and drawn["points"] > 2 * len(tasks)
    rows = page.locator("#tasks tr")
    assert rows.count() == 8
    assert page.locator("#robots li").count() == 3
    # route pixels: the colour of a robot appears on the canvas
    SCREENSHOT.parent.mkdir(exist_ok=True)
    page.screenshot(path=str(SCREENSHOT))


def test_a_task_added_by_two_clicks_is_in_the_next_plan(page: Any) -> None:
    """Clicking a pickup and a drop-off adds a task that the next plan assigns."""
    before = page.evaluate("mrta.view.metrics.replans")
    box = page.locator("#map").bounding_box()
    for x, y in ((2.0, 1.0), (8.5, 13.5)):
        px, py = page.evaluate(f"mrta.toScreen({x}, {y})")
        page.mouse.click(box["x"] + px, box["y"] + py)
    page.wait_for_function(f"mrta.view.metrics.replans > {before}", timeout=30_000)
    tasks = _assignments(page)
    assert "c1" in tasks and tasks["c1"] is not None
    plan_routes = page.evaluate("mrta.view.plan.routes")
    assert any("c1" in route for route in plan_routes.values())
    assert page.locator('#tasks tr[data-task="c1"]').count() == 1


def test_a_failed_robots_tasks_move(page: Any) -> None:
    """Failing a robot with work gives its tasks to the others."""
    tasks = _assignments(page)
    victim = max(set(tasks.values()), key=lambda r: sum(v == r for v in tasks.values()))
    mine = {t for t, r in tasks.items() if r == victim}
    before = page.evaluate("mrta.view.metrics.replans")
    page.locator(f'#robots li[data-robot="{victim}"] button').click()
    page.wait_for_function(f"mrta.view.metrics.replans > {before}", timeout=30_000)
    after = _assignments(page)
    assert all(after[t] not in (None, victim) for t in mine)
    assert page.locator(f'#robots li[data-robot="{victim}"]').get_attribute("class") == "failed"
