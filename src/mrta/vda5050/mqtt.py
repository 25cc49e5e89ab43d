"""A small MQTT link (paho-mqtt 2.x): connect, subscribe, publish, and an inbox queue.

Messages arrive in paho's network thread and wait in :attr:`Link.inbox` for
the owner's main loop, so that the master's dispatcher and the fake AGV's
model are only ever touched by one thread.
"""

from __future__ import annotations

import contextlib
import queue
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

from mrta.errors import InputError, MrtaError

#: Default MQTT port.
DEFAULT_PORT = 1883
#: Seconds to wait for the broker's CONNACK.
CONNECT_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class Broker:
    """Where the broker listens."""

    host: str
    port: int

    @property
    def url(self) -> str:
        """``mqtt://HOST:PORT``."""
        return f"mqtt://{self.host}:{self.port}"


def parse_broker(url: str) -> Broker:
    """``mqtt://HOST[:PORT]`` (or ``HOST[:PORT]``) as a :class:`Broker`.

    Raises
    ------
    InputError
        If it is not such an address.

    Examples
    --------
    >>> parse_broker("mqtt://localhost:1884")
    Broker(host='localhost', port=1884)
    >>> parse_broker("10.0.0.5").port
    1883
    """
    text = url if "://" in url else f"mqtt://{url}"
    try:
        parts = urlsplit(text)
        port = parts.port or DEFAULT_PORT
    except ValueError:
        parts, port = None, 0
    if parts is None or parts.scheme not in ("mqtt", "tcp") or not parts.hostname or port <= 0:
        raise InputError(f"--broker {url!r}: expected mqtt://HOST:PORT")
    if parts.path not in ("", "/") or parts.query or parts.username:
        raise InputError(f"--broker {url!r}: expected mqtt://HOST:PORT (no path, user or query)")
    return Broker(parts.hostname, port)


@dataclass(frozen=True)
class Will:
    """A last will: published by the broker if the client vanishes."""

    topic: str
    payload: bytes
    qos: int = 1
    retain: bool = True


class Link:
    """One MQTT client with its network loop in a thread.

    Parameters
    ----------
    broker
        Where to connect.
    client_id
        The MQTT client id.
    subscriptions
        ``(topic filter, qos)`` pairs, subscribed on every (re)connect.
    will
        The last will, if any.
    keepalive_s
        MQTT keep-alive in seconds (the broker declares the client gone
        after 1.5 times this without a packet).
    on_connect
        Called (in the network thread) after every successful (re)connect.
    """

    def __init__(
        self,
        broker: Broker,
        client_id: str,
        *,
        subscriptions: Sequence[tuple[str, int]] = (),
        will: Will | None = None,
        keepalive_s: int = 15,
        on_connect: Callable[[], None] | None = None,
    ) -> None:
        import paho.mqtt.client as mqtt
        from paho.mqtt.enums import CallbackAPIVersion

        self.broker = broker
        self.inbox: queue.Queue[tuple[str, bytes, bool]] = queue.Queue()
        self._subscriptions = list(subscriptions)
        self._on_connect_hook = on_connect
        self._connected = threading.Event()
        self._refused: str | None = None
        self._client = mqtt.Client(
            CallbackAPIVersion.VERSION2,
            client_id=client_id,
            protocol=mqtt.MQTTv311,
            clean_session=True,
        )
        if will is not None:
            self._client.will_set(will.topic, will.payload, qos=will.qos, retain=will.retain)
        self._client.on_connect = self._handle_connect
        self._client.on_message = self._handle_message
        self._client.on_disconnect = self._handle_disconnect
        self._keepalive = keepalive_s

    # paho callbacks (network thread) ------------------------------------------------
    def _handle_connect(
        self, client: Any, userdata: Any, flags: Any, reason: Any, props: Any
    ) -> None:
        if reason.is_failure:
            self._refused = str(reason)
            return
        for filt, qos in self._subscriptions:
            client.subscribe(filt, qos)
        self._connected.set()
        if self._on_connect_hook is not None:
            self._on_connect_hook()

    def _handle_message(self, client: Any, userdata: Any, msg: Any) -> None:
        self.inbox.put((str(msg.topic), bytes(msg.payload), bool(msg.retain)))

    def _handle_disconnect(
        self, client: Any, userdata: Any, flags: Any, reason: Any, props: Any
    ) -> None:
        self._connected.clear()

    # owner's side ---------------------------------------------------------------------
    def connect(self, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
        """Connect and start the network loop; return once the broker has answered.

        Raises
        ------
        MrtaError
            If the broker cannot be reached or refuses the connection.
        """
        where = self.broker.url
        try:
            self._client.connect(self.broker.host, self.broker.port, keepalive=self._keepalive)
        except OSError as exc:
            raise MrtaError(
                f"cannot connect to the MQTT broker at {where}: {exc.strerror or exc}"
            ) from None
        self._client.loop_start()
        if not self._connected.wait(timeout_s):
            self.close()
            why = self._refused or f"no answer within {timeout_s:g} s"
            raise MrtaError(f"the MQTT broker at {where} refused the connection: {why}")

    @property
    def connected(self) -> bool:
        """True while the client is connected."""
        return self._connected.is_set()

    def publish(self, name: str, payload: bytes, *, qos: int = 0, retain: bool = False) -> None:
        """Publish ``payload`` on topic ``name`` (queued by paho while disconnected)."""
        self._client.publish(name, payload, qos=qos, retain=retain)

    def publish_wait(
        self, name: str, payload: bytes, *, qos: int = 1, retain: bool = False
    ) -> None:
        """Publish and wait (up to 5 s) until the message has left (e.g. before disconnecting)."""
        info = self._client.publish(name, payload, qos=qos, retain=retain)
        with contextlib.suppress(RuntimeError, ValueError):  # not connected: nothing to do
            info.wait_for_publish(5.0)

    def get(self, timeout_s: float) -> tuple[str, bytes, bool] | None:
        """The next received ``(topic, payload, retained)``, or ``None`` after ``timeout_s``."""
        try:
            return self.inbox.get(timeout=max(0.0, timeout_s))
        except queue.Empty:
            return None

    def close(self) -> None:
        """Disconnect with an MQTT DISCONNECT (the broker then drops the last will)."""
        self._client.disconnect()
        self._client.loop_stop()
