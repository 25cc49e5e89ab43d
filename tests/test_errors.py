"""The error hierarchy, as callers and the CLI rely on it."""

from __future__ import annotations

import pytest

from mrta.cli import main
from mrta.errors import InputError, MrtaError, NoSolutionError, UnreachableError
from mrta.problem import Problem, Robot, Task


def test_bad_input_is_caught_as_value_error() -> None:
    """Code that knows only built-in exceptions catches mrta's input errors."""
    with pytest.raises(ValueError, match="duplicate"):
        Problem((Robot("r0", (0, 0)), Robot("r0", (1, 1))), ())
    with pytest.raises(MrtaError):
        Problem((), (Task("t0", (0, 0), (1, 1)),))


@pytest.mark.parametrize("error", [InputError, UnreachableError, NoSolutionError])
def test_every_mrta_error_is_one_cli_line_with_exit_code_2(
    error: type[MrtaError], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Whatever MrtaError a command raises, the CLI prints one line and exits 2."""

    def fail(args: object) -> int:
        raise error("something specific went wrong")

    monkeypatch.setattr("mrta.cli.cmd_generate", fail)
    assert main(["generate"]) == 2
    assert capsys.readouterr().err == "mrta: error: something specific went wrong\n"
