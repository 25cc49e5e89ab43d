"""The web page in a real headless Chromium (Debian's, driven by Playwright).

Skipped, saying why, when Chromium is not installed (``apt-get install chromium``;
``.ci/run`` installs it). Playwright never downloads a browser here.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Iterator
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
#: Where the screenshot test saves the page; docs/serve_page.png is made with
#: MRTA_SERVE_SCREENSHOT=docs/serve_page.png python -m pytest tests/serve/test_page.py -k screenshot
SCREENSHOT_ENV = "MRTA_SERVE_SCREENSHOT"


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Debian's Chromium, headless."""
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _open(browser: Any, url: str) -> Iterator[Any]:
    context = browser.new_context(viewport={"width": 1400, "height": 860})
    p = context.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda exc: errors.append(str(exc)))
    p.goto(url)
    p.wait_for_function("window.mrta && window.mrta.ready", timeout=60_000)
    yield p
    assert not errors, errors
    context.close()


@pytest.fixture(scope="module")
def server(serve: Callable[..., str]) -> str:
    """A real server of the page on 127.0.0.1."""
    return serve()


@pytest.fixture
def page(browser: Any, server: str) -> Iterator[Any]:
    """The page at / (a live fleet of the paper's robots with 8 tasks), loaded and drawn."""
    yield from _open(browser, server + "/")


@pytest.fixture
def plan_page(browser: Any, server: str) -> Iterator[Any]:
    """The page in static planning mode (/?mode=plan)."""
    yield from _open(browser, server + "/?mode=plan")


def _assignments(page: Any) -> dict[str, str | None]:
    return dict(page.evaluate("Object.fromEntries(mrta.view.tasks.map(t => [t.id, t.robot]))"))


def _planned(page: Any) -> dict[str, str]:
    """Task -> robot in the plan the page shows."""
    routes = page.evaluate("mrta.view.plan.routes")
    return {t: rid for rid, route in routes.items() for t in route}


def _click_task(page: Any, pickup: tuple[float, float], dropoff: tuple[float, float]) -> None:
    box = page.locator("#map").bounding_box()
    for x, y in (pickup, dropoff):
        px, py = page.evaluate(f"mrta.toScreen({x}, {y})")
        page.mouse.click(box["x"] + px, box["y"] + py)


@pytest.mark.parametrize("mode", ["page", "plan_page"])
def test_page_draws_the_routes_of_a_solved_instance(mode: str, request: Any) -> None:
    """Every task is planned and each robot with work has its route drawn on the canvas."""
    page = request.getfixturevalue(mode)
    planned = _planned(page)
    assert len(planned) == 8
    assert _assignments(page) == planned
    drawn = page.evaluate("mrta.page.drawn")
    assert drawn["routes"] == len(set(planned.values())) and drawn["points"] > 2 * 8
    assert page.locator("#tasks tr").count() == 8
    assert page.locator("#robots li").count() == 3
    # the canvas holds the robots' colours where routes are drawn (not only the map)
    colours = page.evaluate(
        """(() => {
        const c = document.getElementById('map'), ctx = c.getContext('2d');
        const d = ctx.getImageData(0, 0, c.width, c.height).data;
        let n = 0;
        for (let k = 0; k < d.length; k += 4) {
            const [r, g, b] = [d[k], d[k + 1], d[k + 2]];
            if (Math.max(r, g, b) - Math.min(r, g, b) > 80) n++;  // saturated: a route colour
        }
        return n;
    })()"""
    )
    assert colours > 2000


@pytest.mark.parametrize("mode", ["page", "plan_page"])
def test_a_task_added_by_two_clicks_is_in_the_next_plan(mode: str, request: Any) -> None:
    """Clicking a pickup and then a drop-off adds a task that the next plan assigns."""
    page = request.getfixturevalue(mode)
    _click_task(page, (2.0, 1.0), (8.5, 13.5))
    page.wait_for_function("mrta.view.plan.routes && Object.values(mrta.view.plan.routes)"
                           ".some(r => r.includes('c1'))", timeout=30_000)  # fmt: skip
    assert _planned(page)["c1"] in {"r0", "r1", "r2"}
    assert page.locator('#tasks tr[data-task="c1"]').count() == 1


def test_a_click_in_a_wall_is_refused_with_the_reason(page: Any) -> None:
    """A task whose pickup lies in a shelf is rejected, and the page says why."""
    _click_task(page, (1.7, 4.0), (8.5, 13.5))
    page.wait_for_function("!document.getElementById('toast').hidden", timeout=30_000)
    assert "obstacle" in page.locator("#toast").inner_text()
    assert page.locator('#tasks tr[data-task="c1"]').get_attribute("data-state") == "rejected"


@pytest.mark.parametrize("mode", ["page", "plan_page"])
def test_a_failed_robots_tasks_move(mode: str, request: Any) -> None:
    """Failing the robot with the most tasks gives all of them to the others."""
    page = request.getfixturevalue(mode)
    planned = _planned(page)
    victim = max(sorted(set(planned.values())), key=list(planned.values()).count)
    mine = {t for t, r in planned.items() if r == victim}
    page.locator(f'#robots li[data-robot="{victim}"] button').click()
    page.wait_for_function(
        f"mrta.view.robots.find(r => r.id === '{victim}').status === 'failed'", timeout=30_000
    )
    after = _planned(page)
    assert mine and all(after[t] not in (None, victim) for t in mine)
    assert page.locator(f'#robots li[data-robot="{victim}"]').get_attribute("class") == "failed"
    page.locator(f'#robots li[data-robot="{victim}"] button').click()  # recover
    page.wait_for_function(
        f"mrta.view.robots.find(r => r.id === '{victim}').status !== 'failed'", timeout=30_000
    )


def test_the_shift_runs_and_pauses(page: Any) -> None:
    """Start moves the robots on the server's clock (events arrive by SSE); pause stops it."""
    start = page.evaluate("mrta.view.robots.map(r => [r.x, r.y])")
    page.locator("#run").click()
    page.wait_for_function("mrta.view.running && mrta.view.time > 20", timeout=30_000)
    moved = page.evaluate("mrta.view.robots.map(r => [r.x, r.y])")
    assert moved != start
    page.locator("#run").click()
    page.wait_for_function("!mrta.view.running", timeout=30_000)
    t = page.evaluate("mrta.view.time")
    page.wait_for_timeout(600)
    assert page.evaluate("mrta.view.time") == t
    assert page.locator("#mode").inner_text() == "live fleet · paused"


def test_switching_the_objective_reaches_the_fleet(page: Any, server: str) -> None:
    """Choosing another objective changes the fleet's objective on the server and re-plans."""
    before = page.evaluate("mrta.view.metrics.replans")
    page.locator("#objective").select_option("makespan")
    page.wait_for_function("mrta.page.source.objective === 'makespan'", timeout=30_000)
    assert page.evaluate("mrta.view.metrics.replans") == before + 1
    fleet = page.evaluate("mrta.page.source.id")
    import httpx

    assert httpx.get(f"{server}/fleets/{fleet}").json()["objective"] == "makespan"


@pytest.mark.slow
def test_screenshot_of_a_running_shift(page: Any, tmp_path: Path) -> None:
    """The live page a minute into a shift with a task added, as in docs/serve_page.png."""
    _click_task(page, (2.0, 1.0), (8.5, 13.5))
    page.wait_for_function("'c1' in Object.fromEntries(Object.values(mrta.view.plan.routes)"
                           ".flat().map(t => [t, 1]))", timeout=30_000)  # fmt: skip
    page.locator("#run").click()
    page.wait_for_function("mrta.view.time > 60 && mrta.view.tasks.some(t => t.status === "
                           "'delivered')", timeout=60_000)  # fmt: skip
    page.locator("#run").click()
    page.wait_for_function("!mrta.view.running", timeout=30_000)
    shot = Path(os.environ.get(SCREENSHOT_ENV) or tmp_path / "serve_page.png")
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 50_000


def test_a_fleet_on_another_map_is_drawn_on_its_map(
    browser: Any, serve: Callable[..., str], data_dir: Path
) -> None:
    """Opening /#fleet=ID of a fleet made (by the API) on a second map draws that map."""
    import httpx

    url = serve(maps=("default", str(data_dir / "good" / "map_small.yaml")))
    body = {
        "map": "map_small",
        "robots": [{"id": "a", "start": [0.2, 0.2]}, {"id": "b", "start": [0.5, 1.1]}],
        "tasks": [{"pickup": [0.2, 1.7], "dropoff": [0.5, 0.5]}],
    }
    fleet = httpx.post(url + "/fleets", json=body).json()
    for page in _open(browser, f"{url}/#fleet={fleet['id']}"):
        assert page.evaluate("mrta.page.mapInfo.name") == "map_small"
        assert page.evaluate("mrta.page.source.id") == fleet["id"]
        assert _planned(page) == {"c1": _planned(page)["c1"]}
        assert page.evaluate("mrta.page.drawn.routes") == 1
