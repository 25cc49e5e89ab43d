"""Topics, headers, timestamps and the official schemas."""

from __future__ import annotations

import json

import pytest

from mrta.errors import InputError
from mrta.vda5050.messages import (
    KINDS,
    Headers,
    check_id,
    encode,
    is_utc_timestamp,
    parse_message,
    schema_errors,
    split_topic,
    topic,
)


def test_every_kind_has_its_schema() -> None:
    """Each message kind loads its schema; an empty object breaks all but visualization's."""
    for kind in KINDS:
        assert bool(schema_errors(kind, {})) == (kind != "visualization"), kind
    assert schema_errors("visualization", {"headerId": "x"}) == [
        "$.headerId: 'x' is not of type 'integer'"
    ]


def test_ids_outside_the_allowed_characters_are_refused() -> None:
    """Serials and task ids use A-Z a-z 0-9 _ . : - only (section 6.1.2)."""
    assert check_id("r_0.a:b-c", "x") == "r_0.a:b-c"
    for bad in ("r/0", "r 0", "", "r$", "rö"):
        with pytest.raises(InputError, match="A-Z a-z 0-9"):
            check_id(bad, "serial number")


def test_topics_round_trip() -> None:
    """``interface/v2/manufacturer/serial/kind``, and back."""
    name = topic("uagv", "acme", "r0", "state")
    assert name == "uagv/v2/acme/r0/state"
    assert split_topic(name) == ("r0", "state")
    assert split_topic("uagv/v1/acme/r0/state") is None
    assert split_topic("mrta/v1/task_requests") is None


def test_header_ids_count_per_topic_and_timestamps_are_utc() -> None:
    """headerId +1 per topic; the timestamp is ISO 8601 UTC with Z."""
    h = Headers("acme", "r0")
    ids = [h.make("state")["headerId"] for _ in range(3)]
    assert ids == [0, 1, 2]
    assert h.make("connection")["headerId"] == 0
    stamp = h.make("state")["timestamp"]
    assert stamp.endswith("Z") and is_utc_timestamp(stamp)
    assert not is_utc_timestamp("2024-01-01T10:00:00+01:00")
    assert not is_utc_timestamp("2024-13-01T10:00:00Z")


def test_a_connection_message_validates_and_a_local_time_does_not() -> None:
    """The schemas' date-time format is checked (UTC with Z)."""
    msg = Headers("acme", "r0").message("connection", {"connectionState": "ONLINE"})
    assert schema_errors("connection", msg) == []
    msg["timestamp"] = "2024-01-01T10:00:00+01:00"
    assert schema_errors("connection", msg) == [
        "$.timestamp: '2024-01-01T10:00:00+01:00' is not a 'date-time'"
    ]


def test_paused_is_an_action_status() -> None:
    """The package's copy of state.schema allows PAUSED (patched; the text allows it)."""
    from mrta.vda5050.fake_agv import AgvModel

    msg = Headers("acme", "r0").message("state", AgvModel("acme", "r0", (0, 0)).state_body())
    msg["actionStates"] = [{"actionId": "a", "actionStatus": "PAUSED"}]
    assert schema_errors("state", msg) == []


@pytest.mark.parametrize(
    ("payload", "words"),
    [
        (b"{not json", "state of r0 is not valid JSON"),
        (b"[1, 2]", "must be a JSON object"),
        (b'{"version": "1.1.0"}', "version '1.1.0' is not VDA 5050 2.x"),
        (b'{"version": "2.1.0"}', "breaks the state schema: $: 'headerId' is a required property"),
        (b'{"a": 1, "a": 2}', "appears twice"),
    ],
)
def test_bad_messages_are_one_line_errors(payload: bytes, words: str) -> None:
    """Not JSON, not an object, a wrong version, a schema violation: one line each."""
    with pytest.raises(InputError) as info:
        parse_message(payload, "state", "state of r0")
    assert words in str(info.value)
    assert "\n" not in str(info.value)


def test_a_good_message_parses() -> None:
    """A valid connection message comes back as its dict."""
    msg = Headers("acme", "r0").message("connection", {"connectionState": "OFFLINE"})
    assert parse_message(encode(msg), "connection", "c") == msg
    assert json.loads(encode(msg)) == msg
