"""The Mosquitto helper: a free port, no configuration, stopped by its PID."""

from __future__ import annotations

import os
import socket

import pytest

from mrta.errors import MrtaError
from mrta.vda5050.broker import Mosquitto, free_port


def test_free_port_is_free() -> None:
    """Nothing listens on the port it gives."""
    port = free_port()
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.2):
        pass


def test_the_broker_listens_and_stops(broker: Mosquitto) -> None:
    """It accepts TCP connections while it runs; after stop its process is gone."""
    with socket.create_connection(("127.0.0.1", broker.port), timeout=1):
        pass
    pid = broker.pid
    assert pid is not None
    broker.stop()
    assert broker.pid is None
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_a_missing_broker_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without mosquitto the error says how to install it; a bad path says it cannot start."""
    import mrta.vda5050.broker as mod

    monkeypatch.setattr(mod, "find_mosquitto", lambda: None)
    with pytest.raises(MrtaError, match="apt-get install mosquitto"):
        Mosquitto()
    with pytest.raises(MrtaError, match="cannot start /nonexistent/mosquitto"):
        Mosquitto(executable="/nonexistent/mosquitto").start()
