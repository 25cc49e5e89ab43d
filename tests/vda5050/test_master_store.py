"""``mrta vda5050 run --db``: the master's tasks and orders survive a restart.

Fast tests join the master and fake AGV models without a broker
(:class:`Loopback`); the kill -9 test runs the master as a process on a real
Mosquitto.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from vda5050.harness import MANUFACTURER, Loopback, Spy, finished_stops

from mrta.cli import main
from mrta.dispatch.scenario import DynamicInstance
from mrta.problem import Problem, Robot, Task
from mrta.store import Store, StoreError
from mrta.vda5050.broker import free_port
from mrta.vda5050.fake_agv import AgvModel
from mrta.vda5050.master import RESPONSES_TOPIC, STORE_FLEET, STORE_KIND, Master

ROBOTS = [("r0", (0.0, 0.0)), ("r1", (10.0, 0.0))]
TASKS = [
    Task("t0", (0, 3), (0, 6)),
    Task("t1", (10, 3), (10, 6)),
    Task("t2", (1, 6), (1, 1), release=0.1),
    Task("t3", (9, 6), (9, 1), release=0.1),
]


def _instance(robots: list[tuple[str, tuple[float, float]]] = ROBOTS) -> DynamicInstance:
    fleet = tuple(Robot(rid, start, speed=5.0) for rid, start in robots)
    return DynamicInstance(Problem(fleet, tuple(TASKS), "vda-store"))


def _master(db: str | None) -> Master:
    return Master(
        _instance(), "mqtt://127.0.0.1:1", manufacturer=MANUFACTURER, policy="insertion", db=db
    )


def _agvs() -> dict[str, AgvModel]:
    return {r: AgvModel(MANUFACTURER, r, xy, speed_mps=5.0, action_s=0.05) for r, xy in ROBOTS}


def _status(m: Master) -> dict[str, str]:
    return {t["id"]: t["status"] for t in m.dispatcher.state()["tasks"]}


def _all_delivered(m: Master) -> bool:
    return _status(m) == dict.fromkeys(("t0", "t1", "t2", "t3"), "delivered")


def _drops(lb: Loopback) -> list[str]:
    return [s["task"] for s in lb.master._stops if s["type"] == "dropoff"]


def test_memory_or_none_keeps_nothing(tmp_path: Path) -> None:
    """No ``db`` and ``:memory:`` open no store; a file opens one and creates it."""
    assert _master(None).store is None
    assert _master(":memory:").store is None
    m = _master(str(tmp_path / "m.db"))
    assert m.store is not None and (tmp_path / "m.db").is_file()
    m.close()


def test_a_store_of_other_vehicles_is_refused(tmp_path: Path) -> None:
    """The store holds the fleet of other vehicles: one line naming both, the file kept."""
    db = tmp_path / "m.db"
    lb = Loopback(_master(str(db)), _agvs())
    lb.step()
    lb.master.close()
    with pytest.raises(StoreError, match="holds the tasks of vehicles r0, r1; this master drives"):
        Master(_instance([("r0", (0, 0))]), "mqtt://h:1", manufacturer=MANUFACTURER, db=str(db))
    again = _master(str(db))  # refused without touching it, and not left locked
    assert again.store is not None
    again.close()


def test_restarted_master_takes_up_open_tasks_and_sends_new_orders(tmp_path: Path) -> None:
    """Master 1 stops with tasks open; master 2 on the same store orders them, each done once."""
    db = str(tmp_path / "m.db")
    agvs = _agvs()
    lb1 = Loopback(_master(db), agvs)
    lb1.run_until(lambda: len(_status(lb1.master)) == 4 and bool(_drops(lb1)))
    answers = [d for n, d in lb1.sent if n == RESPONSES_TOPIC]
    assert answers == []  # instance tasks are not answered
    before = _status(lb1.master)
    assert any(s in ("assigned", "picked") for s in before.values()), before
    assert lb1.master.num_saves > 0
    lb1.master.close()  # the process is gone: nothing more is committed
    old_orders = {d["orderId"] for n, d in lb1.sent if n.endswith("/order")}

    lb2 = Loopback(_master(db), agvs)  # the vehicles still run master 1's orders
    assert any("took up" in line and "open task(s)" in line for line in lb2.logs), lb2.logs
    lb2.run_until(lambda: _all_delivered(lb2.master))
    new_orders = {d["orderId"] for n, d in lb2.sent if n.endswith("/order")}
    assert new_orders and not new_orders & old_orders
    drops = _drops(lb1) + _drops(lb2)
    assert sorted(drops) == ["t0", "t1", "t2", "t3"], drops  # each exactly once
    assert lb2.master.dispatcher.now >= lb1.master.dispatcher.now  # time went on
    lb2.master.close()


def test_a_drop_finished_while_the_master_was_away_is_not_done_again(tmp_path: Path) -> None:
    """The vehicle drops while no master runs: the restarted one counts it, orders the rest."""
    db = str(tmp_path / "m.db")
    agvs = _agvs()
    lb1 = Loopback(_master(db), agvs)
    lb1.run_until(lambda: any(a.loads for a in agvs.values()))  # one carries an item
    carrier = next(s for s, a in agvs.items() if a.loads)
    carried = agvs[carrier].loads[0]["loadId"]
    lb1.master.close()
    for _ in range(400):  # the vehicles go on alone until the drop is done
        for a in agvs.values():
            a.step(0.05)
        if not agvs[carrier].loads:
            break
    assert not agvs[carrier].loads
    lb2 = Loopback(_master(db), agvs)
    assert any(f"drop of {carried} FINISHED while the master was away" in x for x in lb2.logs)
    assert _status(lb2.master)[carried] == "delivered"
    lb2.run_until(lambda: _all_delivered(lb2.master))
    drops = _drops(lb1) + _drops(lb2)
    assert sorted(drops) == ["t0", "t1", "t2", "t3"], (drops, lb2.logs)
    lb2.master.close()


def test_every_event_is_committed_before_the_next_order(tmp_path: Path) -> None:
    """What the store holds after each step is what the master knows (orders included)."""
    db = str(tmp_path / "m.db")
    lb = Loopback(_master(db), _agvs())
    lb.run_until(lambda: len(lb.master._stops) >= 3)
    lb.master.close()
    store = Store.open(db)
    fleet = next(f for f in store.fleets(STORE_KIND) if f.id == STORE_FLEET)
    store.close()
    stored = {e["task"]["id"]: e["status"] for e in fleet.state["dispatcher"]["tasks"]}
    assert stored == _status(lb.master)
    ours = {s: o["order_id"] for s, o in fleet.state["orders"].items()}
    assert ours == {s: v.order.order_id for s, v in lb.master.vehicles.items() if v.order}


def test_bad_store_file_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A file that is no store: one line naming it, exit 2, before the broker is tried."""
    inst = tmp_path / "inst.json"
    inst.write_text(json.dumps({"robots": [{"id": "r0", "start": [0, 0]}], "tasks": []}))
    bad = tmp_path / "notes.txt"
    bad.write_text("my notes\n" * 50)
    port = free_port()
    code = main(
        [
            "vda5050",
            "run",
            str(inst),
            "--broker",
            f"mqtt://127.0.0.1:{port}",
            "--manufacturer",
            "acme",
            "--db",
            str(bad),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("mrta: error: ") and err.count("\n") == 1, err
    assert str(bad) in err and "cannot connect" not in err
    assert bad.read_text() == "my notes\n" * 50  # left as it was


# ------------------------------------------------------------ on Mosquitto, a real kill -9


def _master_process(broker_url: str, inst: Path, db: Path, log: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"))
    cmd = [
        sys.executable,
        "-m",
        "mrta",
        "vda5050",
        "run",
        str(inst),
        "--broker",
        broker_url,
        "--manufacturer",
        MANUFACTURER,
        "--policy",
        "insertion",
        "--db",
        str(db),
        "--wait",
        "60",
        "--until-done",
    ]
    return subprocess.Popen(cmd, env=env, stdout=log.open("ab"), stderr=subprocess.STDOUT)


@pytest.mark.slow
def test_kill_9_master_and_restart_on_the_same_db(broker: Any, spy: Spy, tmp_path: Path) -> None:
    """kill -9 the master with tasks open; restarted on its --db, every task is delivered once."""
    from mrta.vda5050.demo import fake_agv_command, spawn_fake_agv, stop_process

    tasks = [
        {"id": "t0", "pickup": [0, 4], "dropoff": [0, 8]},
        {"id": "t1", "pickup": [8, 4], "dropoff": [8, 8]},
        {"id": "t2", "pickup": [1, 8], "dropoff": [1, 2], "release": 0.5},
        {"id": "t3", "pickup": [7, 8], "dropoff": [7, 2], "release": 0.5},
    ]
    inst = tmp_path / "inst.json"
    inst.write_text(
        json.dumps(
            {
                "robots": [
                    {"id": "r0", "start": [0, 0], "speed": 2.0},
                    {"id": "r1", "start": [8, 0], "speed": 2.0},
                ],
                "tasks": tasks,
            }
        )
    )
    db, log = tmp_path / "master.db", tmp_path / "master.log"
    agvs = {
        s: spawn_fake_agv(
            fake_agv_command(broker.url, MANUFACTURER, s, xy, speed_mps=2.0, action_s=0.2)
        )
        for s, xy in (("r0", (0.0, 0.0)), ("r1", (8.0, 0.0)))
    }
    procs = [_master_process(broker.url, inst, db, log)]
    try:
        spy.wait_for(lambda: len(finished_stops(spy)) >= 1, 60)  # a pick done, tasks open
        os.kill(procs[0].pid, signal.SIGKILL)
        procs[0].wait()
        killed_at = len(finished_stops(spy))
        assert sum(1 for _, _, k in finished_stops(spy) if k == "drop") < 4
        time.sleep(1.0)  # the vehicles go on with the dead master's orders meanwhile
        procs.append(_master_process(broker.url, inst, db, log))
        assert procs[1].wait(120) == 0, log.read_text()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        for p in agvs.values():
            stop_process(p)
    text = log.read_text()
    done = finished_stops(spy)
    drops = sorted(t for _, t, k in done if k == "drop")
    assert drops == ["t0", "t1", "t2", "t3"], (done, text)  # every task exactly once
    for tid in ("t0", "t1", "t2", "t3"):
        mine = [(s, k) for s, t, k in done if t == tid]
        assert mine[-1][1] == "drop" and mine[-2] == (mine[-1][0], "pick"), (tid, mine)
    assert "took up" in text and "open task(s) from store" in text, text
    assert all(s.errors == [] for s in spy.messages())
    print(f"killed after {killed_at} finished pick/drop actions; restarted master finished")
    print("\n".join(x for x in text.splitlines() if "took up" in x or "was away" in x))


def test_a_store_in_use_is_refused(tmp_path: Path) -> None:
    """A second master on the file of a running one: one line saying it is in use."""
    db = str(tmp_path / "m.db")
    first = _master(db)
    try:
        with pytest.raises(StoreError, match="in use by another process"):
            _master(db)
    finally:
        first.close()


def test_a_request_is_answered_only_once_committed(tmp_path: Path) -> None:
    """The answer on mrta/v1/task_responses comes after a commit that holds the task."""
    from mrta.vda5050.master import REQUESTS_TOPIC

    lb = Loopback(_master(str(tmp_path / "m.db")), _agvs())
    store = lb.master.store
    assert store is not None
    committed: list[set[str]] = []
    save = store.save_fleet

    def spy_save(fleet_id: str, kind: str, spec: Any, state: Any) -> None:
        save(fleet_id, kind, spec, state)
        committed.append({e["task"]["id"] for e in state["dispatcher"]["tasks"]})

    answered_with: dict[str, set[str]] = {}
    respond = lb.master._respond

    def spy_respond(task_id: str | None, error: str | None) -> None:
        answered_with[str(task_id)] = committed[-1] if committed else set()
        respond(task_id, error)

    store.save_fleet = spy_save  # type: ignore[method-assign]
    lb.master._respond = spy_respond
    lb.master._handle(
        REQUESTS_TOPIC, b'{"task_id": "t9", "pickup": [1, 1], "dropoff": [2, 2]}', False
    )
    lb.step()
    assert "t9" in answered_with and "t9" in answered_with["t9"], answered_with
    lb.master.close()
