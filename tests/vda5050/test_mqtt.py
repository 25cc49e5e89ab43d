"""The MQTT link: broker addresses, connect errors, publish and receive, last will."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from typing import Any

import pytest

from mrta.errors import InputError, MrtaError
from mrta.vda5050.broker import free_port
from mrta.vda5050.mqtt import Broker, Link, parse_broker


@pytest.mark.parametrize(
    ("url", "broker"),
    [
        ("mqtt://localhost:1884", Broker("localhost", 1884)),
        ("tcp://10.0.0.5", Broker("10.0.0.5", 1883)),
        ("broker.local:2000", Broker("broker.local", 2000)),
    ],
)
def test_broker_addresses(url: str, broker: Broker) -> None:
    """mqtt://HOST:PORT, tcp://HOST, HOST:PORT."""
    assert parse_broker(url) == broker


@pytest.mark.parametrize(
    "url", ["http://h:1", "mqtt://", "mqtt://h:99999", "mqtt://h:1/x", "mqtt://u@h"]
)
def test_bad_broker_addresses_are_one_line(url: str) -> None:
    """Anything else: expected mqtt://HOST:PORT."""
    with pytest.raises(InputError, match="expected mqtt://HOST:PORT"):
        parse_broker(url)


def test_no_broker_is_one_line() -> None:
    """Nothing listening: 'cannot connect to the MQTT broker at ...'."""
    link = Link(Broker("127.0.0.1", free_port()), "x")
    with pytest.raises(
        MrtaError, match=r"cannot connect to the MQTT broker at mqtt://127\.0\.0\.1"
    ):
        link.connect(timeout_s=2)


def test_publish_and_receive(broker: Any) -> None:
    """A message published by one link arrives in another's inbox."""
    a = Link(parse_broker(broker.url), "a", subscriptions=[("t/#", 1)])
    a.connect()
    b = Link(parse_broker(broker.url), "b")
    b.connect()
    b.publish_wait("t/x", b"hello", qos=1)
    item = a.get(5)
    assert item == ("t/x", b"hello", False)
    assert a.get(0.05) is None
    a.close()
    b.close()


def test_last_will_is_published_when_the_client_dies(broker: Any) -> None:
    """A process killed with SIGKILL leaves its retained last will."""
    code = textwrap.dedent(
        f"""
        import time
        from mrta.vda5050.mqtt import Link, Will, parse_broker
        link = Link(parse_broker({broker.url!r}), "dies", will=Will("w/x", b"gone"))
        link.connect()
        print("up", flush=True)
        time.sleep(60)
        """
    )
    from mrta.vda5050.demo import child_environment

    p = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, env=child_environment()
    )
    assert p.stdout is not None and p.stdout.readline().strip() == b"up"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    watcher = Link(parse_broker(broker.url), "watch", subscriptions=[("w/#", 1)])
    watcher.connect()
    assert watcher.get(10) == ("w/x", b"gone", True)
    watcher.close()
