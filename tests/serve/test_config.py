"""``ServeConfig``: every bad setting is a one-line InputError naming it; good ones are kept."""

from __future__ import annotations

import dataclasses
from typing import Any

import pytest

from mrta.errors import InputError
from mrta.serve.config import ServeConfig

AT_LEAST_ONE = ("max_tasks", "max_robots", "max_body_bytes", "workers", "max_jobs")
AT_LEAST_ZERO = ("max_queue", "max_fleets")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        *((name, bad) for name in AT_LEAST_ONE for bad in (0, -3, 2.0, True, "5", None)),
        *((name, bad) for name in AT_LEAST_ZERO for bad in (-1, 1.5, False, "0")),
        ("port", -1),
        ("port", 65536),
        ("port", 80.5),
        ("port", "80"),
        ("port", True),
        ("max_time_limit", 0),
        ("max_time_limit", -1.0),
        ("max_time_limit", float("nan")),
        ("max_time_limit", float("inf")),
        ("max_time_limit", "5"),
        ("max_time_limit", True),
        ("token", ""),
        ("token", " \t"),
        ("token", 1234),
        ("maps", ()),
        ("maps", "default"),
    ],
)
def test_a_bad_setting_is_one_line_naming_it(field: str, value: Any) -> None:
    """Each bad value raises InputError (never TypeError), one line, naming the setting."""
    with pytest.raises(InputError) as info:
        ServeConfig(**{field: value})
    message = str(info.value)
    assert "\n" not in message
    assert {"maps": "map"}.get(field, field) in message


@pytest.mark.parametrize(
    "settings",
    [
        {"port": 0},
        {"port": 65535},
        {"max_queue": 0, "max_fleets": 0},
        {"max_tasks": 1, "max_robots": 1, "max_body_bytes": 1, "workers": 1, "max_jobs": 1},
        {"max_time_limit": 1e-3},
        {"max_time_limit": 5},
        {"maps": ("default", "maps/aisle.yaml"), "token": "s3cret"},
        {"maps": ["default"]},
    ],
)
def test_values_at_the_bounds_are_kept(settings: dict[str, Any]) -> None:
    """Values on the edge of each range are accepted and stored as given."""
    config = ServeConfig(**settings)
    for name, value in settings.items():
        assert getattr(config, name) == value


def test_the_token_stays_out_of_the_repr() -> None:
    """A logged config does not show the token; the other settings are there."""
    text = repr(ServeConfig(token="s3cret-value", max_tasks=17))
    assert "s3cret-value" not in text and "max_tasks=17" in text


def test_changed_copies_are_checked_again() -> None:
    """The config is frozen; ``replace`` makes a checked copy."""
    config = ServeConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.workers = 4  # type: ignore[misc]
    assert dataclasses.replace(config, workers=4).workers == 4
    with pytest.raises(InputError, match="workers"):
        dataclasses.replace(config, workers=0)
