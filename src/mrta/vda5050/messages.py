"""VDA 5050 2.1.0 messages: topics, headers, timestamps, and checks against the official schemas.

Every message of the standard is one JSON object on the topic
``INTERFACE/v2/MANUFACTURER/SERIAL/KIND`` (section 6.3), ``KIND`` one of
:data:`KINDS`. It starts with a header (section 6.4): ``headerId`` (counted
per topic, +1 per message sent), ``timestamp`` (ISO 8601, UTC, ``Z``),
``version``, ``manufacturer``, ``serialNumber``.

:func:`parse_message` turns received bytes into a checked message, or raises
:class:`~mrta.errors.InputError` with one line that says what is wrong: not
JSON, a major version other than 2, or the first violation of the schema.
The schemas are the official ones, shipped in ``mrta/vda5050/schemas/``
(MIT licence; two known defects patched, see the README there).
"""

from __future__ import annotations

import json
import re
import threading
from datetime import UTC, datetime
from functools import cache
from importlib import resources
from typing import Any

from mrta.errors import InputError
from mrta.io import no_duplicate_keys

#: The protocol version spoken here, and the major version in topics.
VERSION = "2.1.0"
MAJOR = "v2"
#: Default first topic level (``interfaceName``).
DEFAULT_INTERFACE = "uagv"
#: Message kinds (topics) and their schema files.
KINDS = ("order", "instantActions", "state", "connection", "factsheet", "visualization")
#: Characters allowed in ids that go into topics (serial numbers) and node ids (section 6.1.2).
ID_PATTERN = re.compile(r"[A-Za-z0-9_.:\-]+")
#: Longest text echoed back in an error about it.
_ECHO_CHARS = 80
_TIMESTAMP = re.compile(r"\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(\.\d+)?Z")


def check_id(value: str, what: str) -> str:
    """``value`` if it is a non-empty id of the characters ``A-Z a-z 0-9 _ . : -``.

    Raises
    ------
    InputError
        Otherwise, naming ``what``.

    Examples
    --------
    >>> check_id("r0", "serial number")
    'r0'
    >>> try:
    ...     check_id("r 0", "serial number")
    ... except InputError as exc:
    ...     print(exc)
    serial number 'r 0': VDA 5050 ids use only the characters A-Z a-z 0-9 _ . : -
    """
    if not isinstance(value, str) or not ID_PATTERN.fullmatch(value):
        raise InputError(
            f"{what} {value!r}: VDA 5050 ids use only the characters A-Z a-z 0-9 _ . : -"
        )
    return value


def topic(interface: str, manufacturer: str, serial: str, kind: str) -> str:
    """``INTERFACE/v2/MANUFACTURER/SERIAL/KIND``.

    Examples
    --------
    >>> topic("uagv", "acme", "r0", "order")
    'uagv/v2/acme/r0/order'
    """
    return f"{interface}/{MAJOR}/{manufacturer}/{serial}/{kind}"


def split_topic(name: str) -> tuple[str, str] | None:
    """``(serial, kind)`` of a VDA 5050 topic, or ``None`` if it is not one."""
    parts = name.split("/")
    if len(parts) != 5 or parts[1] != MAJOR:
        return None
    return parts[3], parts[4]


def timestamp(when: datetime | None = None) -> str:
    """ISO 8601 UTC to the millisecond with ``Z``, as the header wants.

    Examples
    --------
    >>> timestamp(datetime(2017, 4, 15, 11, 40, 3, 120000, tzinfo=UTC))
    '2017-04-15T11:40:03.120Z'
    """
    moment = (when or datetime.now(UTC)).astimezone(UTC)
    return moment.strftime("%Y-%m-%dT%H:%M:%S.") + f"{moment.microsecond // 1000:03d}Z"


def is_utc_timestamp(text: object) -> bool:
    """True for an ISO 8601 date-time in UTC ending in ``Z`` (``YYYY-MM-DDTHH:mm:ss.ffZ``)."""
    if not isinstance(text, str) or not _TIMESTAMP.fullmatch(text):
        return False
    try:
        datetime.fromisoformat(text[:-1])
    except ValueError:
        return False
    return True


class Headers:
    """Message headers of one vehicle: ``headerId`` counted per topic from 0.

    Thread-safe: a header may be made in MQTT's network thread (the last will)
    and in the main loop.

    Examples
    --------
    >>> h = Headers("acme", "r0")
    >>> h.make("state")["headerId"], h.make("state")["headerId"], h.make("order")["headerId"]
    (0, 1, 0)
    """

    def __init__(self, manufacturer: str, serial: str) -> None:
        self.manufacturer = manufacturer
        self.serial = serial
        self._next: dict[str, int] = {}
        self._lock = threading.Lock()

    def make(self, kind: str) -> dict[str, Any]:
        """The next header for topic ``kind``."""
        with self._lock:
            n = self._next.get(kind, 0)
            self._next[kind] = n + 1
        return {
            "headerId": n,
            "timestamp": timestamp(),
            "version": VERSION,
            "manufacturer": self.manufacturer,
            "serialNumber": self.serial,
        }

    def message(self, kind: str, body: dict[str, Any]) -> dict[str, Any]:
        """``body`` with the next header of ``kind`` in front."""
        return {**self.make(kind), **body}


@cache
def _validator(kind: str) -> Any:
    from jsonschema import Draft202012Validator, FormatChecker

    if kind not in KINDS:
        raise InputError(f"unknown VDA 5050 message kind {kind!r}; known: {', '.join(KINDS)}")
    text = (
        resources.files("mrta.vda5050")
        .joinpath("schemas")
        .joinpath(f"{kind}.schema")
        .read_text("utf-8")
    )
    checker = FormatChecker(formats=())
    checker.checks("date-time")(is_utc_timestamp)
    return Draft202012Validator(json.loads(text), format_checker=checker)


def schema_errors(kind: str, message: Any) -> list[str]:
    """Every violation of the official 2.1.0 schema of ``kind``, one line each (``[]``: valid).

    ``timestamp`` must be UTC with ``Z`` (the schemas' ``date-time`` format,
    read as the standard's header defines it).

    Examples
    --------
    >>> schema_errors("connection", {"headerId": 0})[0]
    "$: 'timestamp' is a required property"
    """
    errors = sorted(_validator(kind).iter_errors(message), key=lambda e: str(list(e.absolute_path)))
    return [f"{e.json_path}: {_short(e.message)}" for e in errors]


def _short(text: str) -> str:
    text = " ".join(text.split())
    return text if len(text) <= 160 else text[:157] + "..."


def parse_message(payload: bytes | str, kind: str, where: str) -> dict[str, Any]:
    """A received message of ``kind``, checked: JSON, version 2.x, the official schema.

    Raises
    ------
    InputError
        One line naming ``where`` (e.g. ``"state of r0"``) and the first
        thing wrong.

    Examples
    --------
    >>> try:
    ...     parse_message(b'{"headerId": 1', "state", "state of r0")
    ... except InputError as exc:
    ...     print(exc)
    state of r0 is not valid JSON (Expecting ',' delimiter at column 15): '{"headerId": 1'
    """
    text = payload.decode("utf-8", "replace") if isinstance(payload, bytes) else payload
    try:
        data = json.loads(text, object_pairs_hook=no_duplicate_keys)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except RecursionError:
        raise InputError(f"{where}: nested too deeply to be read") from None
    except json.JSONDecodeError as exc:
        shown = text if len(text) <= _ECHO_CHARS else text[:_ECHO_CHARS] + "..."
        raise InputError(
            f"{where} is not valid JSON ({exc.msg} at column {exc.colno}): {shown!r}"
        ) from None
    if not isinstance(data, dict):
        raise InputError(f"{where} must be a JSON object, got {type(data).__name__}")
    version = data.get("version")
    if not (isinstance(version, str) and version.split(".")[0] == VERSION.split(".")[0]):
        raise InputError(
            f"{where}: version {version!r} is not VDA 5050 2.x (this side speaks {VERSION})"
        )
    errors = schema_errors(kind, data)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise InputError(f"{where} breaks the {kind} schema: {errors[0]}{more}")
    return data


def encode(message: dict[str, Any]) -> bytes:
    """The JSON bytes sent on the wire."""
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode("utf-8")
