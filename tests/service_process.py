"""The service as a real child process on a free loopback port (no tests here): one helper for
every test that needs ``cassia serve`` or the uvicorn app factory running for real, plus the
seeded knowledge base those tests copy instead of seeding (and reasoning) again."""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import httpx

from ontology import KnowledgeBase
from server.knowledge import KB_FILE

PORT = "{port}"  # in a command: replaced by the port each start listens on
STARTUP_S = 120.0
POLL_S = 0.25
STOP_WAIT_S = 20
LOG_TAIL = 3000
BIND_ATTEMPTS = 3
ADDRESS_IN_USE = "address already in use"  # uvicorn's log when it cannot bind


def free_port() -> int:
    """A loopback TCP port that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def seeded_template(base: Path) -> Path:
    """A knowledge-base file seeded with the kitchen, under ``base``, made once per session
    (seeding runs the reasoner; copying it is instant)."""
    template = base / "seeded-kb" / KB_FILE
    if not template.exists():
        template.parent.mkdir(parents=True, exist_ok=True)
        KnowledgeBase.open(template, seed=True).close()
    return template


def seeded_copy(base: Path, data_dir: Path) -> Path:
    """``data_dir`` holding a copy of the knowledge base :func:`seeded_template` seeds under
    ``base``."""
    data_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy(seeded_template(base), data_dir / KB_FILE)
    return data_dir


def cassia_serve_command(data_dir: Path) -> list[str]:
    """``cassia serve`` over ``data_dir`` (it generates ``DATA_DIR/api-token``)."""
    return [sys.executable, "-m", "clients.cli", "serve", "--port", PORT,
            "--data", str(data_dir)]


def uvicorn_factory_command(factory: str = "server.app:create_app") -> list[str]:
    """``uvicorn --factory`` on loopback; the app reads its settings (``CASSIA_DATA_DIR``,
    ``CASSIA_API_TOKEN``, ...) from the environment."""
    return [sys.executable, "-m", "uvicorn", "--factory", factory,
            "--host", "127.0.0.1", "--port", PORT]


class ServiceProcess:
    """``command`` in a child process serving over ``data_dir``, its output appended to
    ``log_path``. Each :meth:`start` picks a new free port (every :data:`PORT` in ``command``
    becomes it) and returns once ``GET /health`` answers 200."""

    def __init__(self, data_dir: Path, log_path: Path, *, command: Sequence[str],
                 env: Mapping[str, str] = {}, startup_s: float = STARTUP_S) -> None:
        self.data_dir, self.log_path = data_dir, log_path
        self.command, self.env, self.startup_s = list(command), dict(env), startup_s
        self.proc: subprocess.Popen[bytes] | None = None
        self.url = ""

    def start(self) -> ServiceProcess:
        """Start the process with inherited ``CASSIA_*`` variables removed and ``env`` applied;
        wait up to ``startup_s`` for ``/health``. Raises :class:`RuntimeError` with the log's
        tail if the process exits first or never gets healthy (it is stopped then). A port
        that was taken between :func:`free_port` and the service binding it (another
        process's outgoing connection got it as its local port) is no failure of the service:
        it is started again on another port, up to :data:`BIND_ATTEMPTS` times."""
        for attempt in range(1, BIND_ATTEMPTS + 1):
            logged = self.log_path.stat().st_size if self.log_path.exists() else 0
            try:
                return self._start_once()
            except RuntimeError:
                with open(self.log_path, "rb") as log:
                    log.seek(logged)
                    lost_port = ADDRESS_IN_USE in log.read().decode(errors="replace")
                if not lost_port or attempt == BIND_ATTEMPTS:
                    raise
        raise AssertionError("unreachable")

    def _start_once(self) -> ServiceProcess:
        port = free_port()
        self.url = f"http://127.0.0.1:{port}"
        env = {k: v for k, v in os.environ.items() if not k.startswith("CASSIA_")}
        env.update(self.env)
        argv = [arg.replace(PORT, str(port)) for arg in self.command]
        with open(self.log_path, "ab") as log:
            self.proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=env)
        deadline = time.monotonic() + self.startup_s
        while time.monotonic() < deadline:
            code = self.proc.poll()
            if code is not None:
                self.proc = None
                raise RuntimeError(f"service exited with {code}: {self._tail()}")
            try:
                if httpx.get(f"{self.url}/health", timeout=2).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(POLL_S)
        self.stop()
        raise RuntimeError(f"service not healthy in {self.startup_s} s: {self._tail()}")

    def stop(self) -> None:
        """Terminate; kill if still running after 20 s."""
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=STOP_WAIT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self.proc = None

    def kill(self) -> None:
        """``kill -9``: no shutdown code runs."""
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=STOP_WAIT_S)
        self.proc = None

    def log(self) -> str:
        """Everything the process (and earlier starts) wrote."""
        return self.log_path.read_text(errors="replace")

    @property
    def token(self) -> str:
        """The write token: ``CASSIA_API_TOKEN`` if ``env`` sets one, else the one the service
        generated into ``DATA_DIR/api-token``."""
        if self.env.get("CASSIA_API_TOKEN"):
            return self.env["CASSIA_API_TOKEN"]
        return (self.data_dir / "api-token").read_text().strip()

    def _tail(self) -> str:
        return self.log()[-LOG_TAIL:] if self.log_path.exists() else ""
