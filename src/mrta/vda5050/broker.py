"""A Mosquitto broker of our own: on a free local port, no configuration, stopped by its PID.

``mrta vda5050 demo`` starts one when no ``--broker`` is given, and the tests
run against one (Debian's ``mosquitto`` package; ``apt-get install
mosquitto``).
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time
from types import TracebackType

from mrta.errors import MrtaError

#: Where Debian installs the broker (``/usr/sbin`` is not on every user's PATH).
MOSQUITTO_PATHS = ("/usr/sbin/mosquitto", "/usr/local/sbin/mosquitto")
#: Seconds to wait for the broker to accept connections.
START_TIMEOUT_S = 10.0


def find_mosquitto() -> str | None:
    """The path of the ``mosquitto`` executable, or ``None`` if it is not installed."""
    found = shutil.which("mosquitto")
    if found:
        return found
    return next((p for p in MOSQUITTO_PATHS if os.access(p, os.X_OK)), None)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Mosquitto:
    """``mosquitto -p PORT`` as a child process (a context manager).

    Parameters
    ----------
    port
        TCP port (default: a free one).
    executable
        The broker (default: :func:`find_mosquitto`).

    Raises
    ------
    MrtaError
        If Mosquitto is not installed or does not start.
    """

    def __init__(self, port: int | None = None, executable: str | None = None) -> None:
        exe = executable or find_mosquitto()
        if exe is None:
            raise MrtaError(
                "mosquitto is not installed (Debian/Ubuntu: apt-get install mosquitto); "
                "or give --broker mqtt://HOST:PORT of a running broker"
            )
        self.executable = exe
        self.port = port or free_port()
        self.process: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        """``mqtt://127.0.0.1:PORT``."""
        return f"mqtt://127.0.0.1:{self.port}"

    @property
    def pid(self) -> int | None:
        """The broker's process id while it runs."""
        return None if self.process is None else self.process.pid

    def start(self) -> Mosquitto:
        """Start the broker and wait until it accepts connections."""
        # No config file: mosquitto 2 then listens on the loopback interface only.
        try:
            self.process = subprocess.Popen(
                [self.executable, "-p", str(self.port)],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )
        except OSError as exc:
            raise MrtaError(f"cannot start {self.executable}: {exc.strerror or exc}") from None
        end = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < end:
            if self.process.poll() is not None:
                err = (self.process.stderr.read() if self.process.stderr else b"").decode()
                raise MrtaError(
                    f"mosquitto exited at start (code {self.process.returncode}): "
                    + (" ".join(err.split()) or "no message")
                )
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return self
            except OSError:
                time.sleep(0.05)
        self.stop()
        raise MrtaError(f"mosquitto did not listen on port {self.port} within {START_TIMEOUT_S} s")

    def stop(self) -> None:
        """Stop the broker by its PID (SIGTERM, then SIGKILL after 5 s)."""
        p = self.process
        if p is None:
            return
        if p.poll() is None:
            os.kill(p.pid, signal.SIGTERM)
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.kill(p.pid, signal.SIGKILL)
                p.wait()
        if p.stderr is not None:
            p.stderr.close()
        self.process = None

    def __enter__(self) -> Mosquitto:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
