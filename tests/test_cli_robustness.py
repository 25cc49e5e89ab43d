"""Every command, given bad input, says what is wrong in one line, exits 2 and loses nothing.

The bad files live in ``tests/data/bad/`` (instances), ``tests/data/bad/plans/``,
``tests/data/bad/map_*.yaml`` and ``tests/data/bad/export/``.
"""

from __future__ import annotations

import errno
import json
import tempfile
from pathlib import Path
from typing import IO, Any

import pytest
import yaml
from helpers import run_mrta
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mrta.io as mio

DATA = Path(__file__).parent / "data"
GOOD = DATA / "good" / "paper5.json"
BAD = DATA / "bad"


@pytest.fixture(scope="module")
def good_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A valid plan of paper5, written by mrta solve."""
    from helpers import run_cli

    path = tmp_path_factory.mktemp("plan") / "plan.json"
    assert run_cli(["solve", str(GOOD), "--solver", "greedy", "--out", str(path)]) == 0
    return path


def _one_line_error(code: int, err: str) -> str:
    assert code == 2, err
    assert "Traceback" not in err
    errors = [ln for ln in err.strip().splitlines() if ln.startswith("mrta: error: ")]
    assert len(errors) == 1 and err.strip().splitlines()[-1] == errors[0], err
    return errors[0]


CASES = [
    # (arguments, words in the error); {good}, {plan}, {bad}, {tmp} are filled in
    (["solve", "{bad}/coordinate_huge_int.json"], "tasks[0].pickup[0]"),
    (["solve", "{bad}/speed_denormal.json"], "speed must be positive"),
    (["solve", "{bad}/nested_deep.json"], "nested more than 32 levels"),
    (["solve", "{bad}/task_id_surrogate.json"], "tasks[0]: 'id' must be valid Unicode text"),
    (["dispatch", "{bad}/dynamic/event_time_1e308.json"], "events[0]: time must be at most"),
    (["dispatch", "{bad}/dynamic/event_time_huge_int.json"], "events[0].time"),
    (["dispatch", "{bad}/dynamic/event_robot_not_string.json"], "events[0]: robot must be"),
    (["dispatch", "{bad}/dynamic/event_robot_surrogate.json"], "events[0]: robot must be valid"),
    (["dispatch", "{bad}/dynamic/release_1e300.json"], "release must be at most"),
    (["generate", "--tasks", "١٢"], "'١٢' is not an integer"),
    (["solve", "{good}", "--param", "ants=١٢"], "parameter 'ants'"),
    (["solve", "{good}", "--out", "{tmp}"], "is a folder"),
    (["solve", "{good}", "--out", "/dev/full"], "not a regular file"),
    (["solve", "{good}", "--out", "{tmp}/no/such/p.json"], "does not exist"),
    (["solve", "{good}", "--plot", "{tmp}/p.nope"], "unknown picture format"),
    (["solve", "{good}", "--param", "ants=1000000000"], "ants=1000000000 x 5 tasks"),
    (["solve", "{good}", "--solver", "pso", "--param", "particles=1000000000"], "particles"),
    (["solve", "{good}", "--solver", "milp", "--param", "threads=100000"], "threads=100000"),
    (["solve", "{good}", "--map", "{bad}/map_nested_deep.yaml"], "nested"),
    (["solve", "{good}", "--map", "{bad}/map_origin_huge.yaml"], "largest coordinate"),
    (["solve", "{good}", "--map", "{bad}/map_resolution_huge_int.yaml"], "too large"),
    (["solve", "{good}", "--map", "{bad}/map_duplicate_key.yaml"], "appears twice"),
    (["solve", "{good}", "--map", "{bad}/map_image_too_many_pixels.yaml"], "pixels"),
    (["generate", "--out", "{tmp}"], "is a folder"),
    (["evaluate", "{good}", "{bad}/plans/plan_of_another_instance.json"], "made for instance"),
    (["evaluate", "{good}", "{bad}/plans/plan_nested_deep.json"], "nested"),
    (["evaluate", "{good}", "{bad}/plans/plan_routes_not_object.json"], "routes"),
    (["simulate", "{good}", "{bad}/plans/plan_of_another_instance.json"], "made for instance"),
    (["simulate", "{good}", "{plan}", "--dwell", "1e6"], "steps"),
    (["simulate", "{good}", "{plan}", "--dwell", "1e300"], "at most"),
    (["simulate", "{good}", "{plan}", "--dt", "1e-5"], "'dt' must lie in"),
    (["simulate", "{good}", "{plan}", "--max-sim-time", "1e9"], "at most"),
    (["simulate", "{good}", "{plan}", "--gif-frames", "0"], "must be >= 2"),
    (["simulate", "{good}", "{plan}", "--out", "{tmp}/sim.txt"], "must end with .json"),
    (["simulate", "{good}", "{plan}", "--gif", "{tmp}/run.png"], "must end with .gif"),
    (["simulate", "{good}", "{plan}", "--png", "{tmp}"], "is a folder"),
    (
        [
            "export",
            "nav2",
            "{good}",
            "{bad}/plans/plan_of_another_instance.json",
            "--out",
            "{tmp}/n",
        ],
        "made for instance",
    ),
]


@pytest.mark.parametrize(("args", "words"), CASES)
def test_bad_input_gives_one_line_and_exit_2(
    args: list[str],
    words: str,
    good_plan: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """One line naming the defect, exit 2, no traceback, and nothing written."""
    filled = [a.format(good=GOOD, plan=good_plan, bad=BAD, tmp=tmp_path) for a in args]
    code, _, err = run_mrta(filled, capsys)
    line = _one_line_error(code, err)
    assert words in line
    assert not list(tmp_path.iterdir())


def test_input_file_over_the_cap(monkeypatch: pytest.MonkeyPatch, capsys: Any) -> None:
    """mrta solve /dev/zero stops at the size cap instead of reading until memory runs out."""
    monkeypatch.setenv("MRTA_MAX_FILE_MB", "0.01")
    code, _, err = run_mrta(["solve", "/dev/zero"], capsys)
    assert "MRTA_MAX_FILE_MB" in _one_line_error(code, err)


def test_full_disk_keeps_the_old_plan(
    good_plan: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    """A disk that fills up while a plan is written over a good one leaves the good one."""
    out = tmp_path / "plan.json"
    out.write_bytes(good_plan.read_bytes())

    def full(fh: IO[Any], data: str | bytes) -> None:
        fh.write(data[:100])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(mio, "_write", full)
    code, _, err = run_mrta(["solve", str(GOOD), "--solver", "greedy", "--out", str(out)], capsys)
    line = _one_line_error(code, err)
    assert str(out) in line and "No space left on device" in line and "unchanged" in line
    assert json.loads(out.read_text()) == json.loads(good_plan.read_text())
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_export_with_two_robots_on_one_ros_name(tmp_path: Path, capsys: Any) -> None:
    """r-1 and r_1 map to one ROS namespace: refused before anything is written."""
    inst = BAD / "export" / "robots_one_ros_name.json"
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps({"routes": {"r-1": ["t0", "t1", "t2", "t3", "t4"]}}))
    for kind in ("nav2", "rosbag"):
        code, _, err = run_mrta(
            ["export", kind, str(inst), str(plan), "--out", str(tmp_path / kind)], capsys
        )
        assert "one ROS namespace" in _one_line_error(code, err)
        assert not (tmp_path / kind).exists()


def test_export_into_a_foreign_folder_needs_force(
    good_plan: Path, tmp_path: Path, capsys: Any
) -> None:
    """A folder holding the user's own files is refused; --force replaces it as a whole."""
    out = tmp_path / "mission"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    args = ["export", "nav2", str(GOOD), str(good_plan), "--out", str(out)]
    code, _, err = run_mrta(args, capsys)
    assert "--force" in _one_line_error(code, err)
    assert (out / "notes.txt").read_text() == "mine"
    code, _, err = run_mrta([*args, "--force"], capsys)
    assert code == 0, err
    assert not (out / "notes.txt").exists() and (out / "mission.yaml").is_file()
    code, _, err = run_mrta(args, capsys)  # mrta's own folder: replaced without --force
    assert code == 0, err


def test_debug_shows_the_traceback(capsys: Any) -> None:
    """--debug (anywhere on the line) prints the traceback before the one-line error."""
    code, _, err = run_mrta(["solve", str(BAD / "nested_deep.json"), "--debug"], capsys)
    assert code == 2 and "Traceback" in err and err.strip().splitlines()[-1].startswith("mrta:")


def test_unexpected_errors_are_one_line(monkeypatch: pytest.MonkeyPatch, capsys: Any) -> None:
    """Memory, recursion and unforeseen errors deep inside become one line, exit 2."""
    import mrta.cli

    for exc, words in (
        (MemoryError(), "out of memory"),
        (RecursionError(), "nested too deeply"),
        (OverflowError("math range error"), "too large"),
        (KeyError("x"), "internal error: KeyError"),
    ):

        def boom(*args: Any, exc: BaseException = exc, **kwargs: Any) -> Any:
            raise exc

        monkeypatch.setattr(mrta.cli, "load_instance", boom)
        code, _, err = run_mrta(["solve", str(GOOD)], capsys)
        assert words in _one_line_error(code, err)


def test_ctrl_c_during_a_simulation_exits_130(
    good_plan: Path, monkeypatch: pytest.MonkeyPatch, capsys: Any
) -> None:
    """Ctrl-C after start-up: exit 130 and one line."""
    import mrta.sim

    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(mrta.sim, "simulate", interrupted)
    code, _, err = run_mrta(["simulate", str(GOOD), str(good_plan)], capsys)
    assert code == 130 and err.strip() == "mrta: interrupted"


# -- property tests: random bytes and random JSON never give a traceback ---------------
_json = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(["robots", "tasks", "id", "start", "pickup", "dropoff", "speed", "x"]),
            inner,
            max_size=4,
        )
    ),
    max_leaves=20,
)
_instance = st.fixed_dictionaries(
    {"robots": st.lists(_json, max_size=3), "tasks": st.lists(_json, max_size=3)}
)


def _no_traceback(args: list[str], capsys: Any) -> None:
    code, _, err = run_mrta(args, capsys)
    assert "Traceback" not in err
    assert code in (0, 2), err
    if code == 2:
        assert err.strip().splitlines()[-1].startswith("mrta: error: ")


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.binary(max_size=300))
def test_random_bytes_never_give_a_traceback(data: bytes, capsys: Any) -> None:
    """Any bytes as an instance, a plan or a map file: exit 0 or one-line exit 2."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.json"
        path.write_bytes(data)
        _no_traceback(["solve", str(path), "--solver", "greedy"], capsys)
        _no_traceback(["evaluate", str(GOOD), str(path)], capsys)
        yaml_path = Path(tmp) / "m.yaml"
        yaml_path.write_bytes(data)
        _no_traceback(["solve", str(GOOD), "--solver", "greedy", "--map", str(yaml_path)], capsys)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(value=_json | _instance)
def test_random_json_never_gives_a_traceback(value: Any, capsys: Any) -> None:
    """Any JSON value as an instance or plan, or as map YAML: exit 0 or one-line exit 2."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "f.json"
        path.write_text(json.dumps(value))
        _no_traceback(["solve", str(path), "--solver", "greedy"], capsys)
        _no_traceback(["evaluate", str(GOOD), str(path)], capsys)
        yaml_path = Path(tmp) / "m.yaml"
        yaml_path.write_text(yaml.safe_dump(value))
        _no_traceback(["solve", str(GOOD), "--solver", "greedy", "--map", str(yaml_path)], capsys)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["solve", str(GOOD), "--seed", "9" * 30], "below 2**63"),
        (["generate", "--scenario", "random", "--robots", "1000000000", "--tasks", "2"], "1 TB"),
        (["generate", "--scenario", "random", "--width", "1e308", "--tasks", "3"], "larger than"),
        (["demo", "--tasks", "100000000"], "generating 3 robots and 100000000 tasks"),
        (["solve", str(GOOD), "--map", "default", "--robot-radius", "1e300"], "at most 100 m"),
        (["bench", "paper", "--sizes", "3", "--runs", "1000000000"], "solves, more than"),
    ],
)
def test_absurd_sizes_are_refused_at_once(args: list[str], words: str, capsys: Any) -> None:
    """Seeds, counts, areas and radii that would hang or exhaust memory: one line, exit 2."""
    code, _, err = run_mrta(args, capsys)
    assert words in _one_line_error(code, err)
