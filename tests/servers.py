"""Start `panel serve` (or the image's entry point) in a subprocess on loopback and wait until it is live.

Shared by the Docker, security and browser tests and by `benchmarks/load_sessions.py`. A server is
live when Panel's `--liveness` endpoint answers 200 for the app, i.e. the app's script has run once
without error; a server that exits or answers 500 fails at once with its log, not after a timeout.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PANEL = str(Path(sys.executable).with_name("panel"))
"""The `panel` next to this interpreter, so the tests serve with the environment they run in."""


def free_port() -> int:
    """Return a TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def venv_env(**overrides: str) -> dict[str, str]:
    """Return os.environ with this interpreter's bin directory first on PATH, the server's prewarm off unless the
    environment says otherwise, plus `overrides`."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("SLOSH_PREWARM", "0")  # test servers compute only what each test asks for (app.prewarm)
    env.update(overrides)
    return env


class ServerError(RuntimeError):
    """The server exited or could not serve its app; the message carries the tail of its log."""


@dataclass
class PanelServer:
    """A running server subprocess: its port, its log file and the app endpoint to check (e.g. "/app")."""

    process: subprocess.Popen
    port: int
    log_path: Path
    endpoint: str
    started: float = field(default_factory=time.perf_counter)
    live_after: float | None = None
    """Seconds from start until the liveness endpoint answered 200 for `endpoint`."""

    def url(self, path: str = "") -> str:
        """Return http://127.0.0.1:<port><path>."""
        return f"http://127.0.0.1:{self.port}{path}"

    def log(self, tail: int = 60) -> str:
        """Return the last `tail` lines of the server's stdout and stderr."""
        lines = self.log_path.read_text(encoding="utf-8", errors="replace").splitlines()
        return "\n".join(lines[-tail:])

    def wait_live(self, timeout: float = 60.0) -> float:
        """Block until the app at `endpoint` is served; return the seconds since start (raise ServerError)."""
        url = self.url(f"/liveness?endpoint={self.endpoint}")
        deadline = self.started + timeout
        while time.perf_counter() < deadline:
            if self.process.poll() is not None:
                raise ServerError(f"server exited with status {self.process.returncode}:\n{self.log()}")
            try:
                with urllib.request.urlopen(url, timeout=5) as response:
                    if response.status == 200 and json.load(response).get(self.endpoint) is True:
                        self.live_after = time.perf_counter() - self.started
                        return self.live_after
            except urllib.error.HTTPError as error:
                if error.code == 500:
                    raise ServerError(f"{url} answered 500: {error.read().decode()}\n{self.log()}") from None
            except OSError:
                pass
            time.sleep(0.1)
        raise ServerError(f"{url} not live after {timeout} s:\n{self.log()}")

    def stop(self, timeout: float = 10.0) -> int:
        """Send SIGTERM (then SIGKILL after `timeout` s) to the server's process group; return its status."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout)
        return self.process.returncode


def start(argv: list[str], *, port: int, log_path: Path, endpoint: str = "/app",
          env: dict[str, str] | None = None) -> PanelServer:
    """Start `argv` from the repository root in its own process group, output to `log_path`; don't wait."""
    log_path.parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "wb") as log:
        process = subprocess.Popen(argv, cwd=REPO, env=env or venv_env(), stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, start_new_session=True)
    return PanelServer(process=process, port=port, log_path=log_path, endpoint=endpoint)


def serve(*targets: str, log_path: Path, port: int | None = None, endpoint: str | None = None,
          extra: tuple[str, ...] = (), timeout: float = 60.0) -> PanelServer:
    """Return a live `panel serve <targets> --address 127.0.0.1 --port P --liveness ...` server.

    `targets` are paths relative to the repository root (default `app`); `endpoint` is the app whose
    liveness is awaited (default: the first target's). Websocket connections are allowed from
    127.0.0.1:P and localhost:P only.
    """
    targets = targets or ("app",)
    port = port or free_port()
    argv = [PANEL, "serve", *targets, "--address", "127.0.0.1", "--port", str(port), "--liveness",
            "--allow-websocket-origin", f"127.0.0.1:{port}", "--allow-websocket-origin", f"localhost:{port}", *extra]
    server = start(argv, port=port, log_path=log_path, endpoint=endpoint or f"/{Path(targets[0]).stem}")
    try:
        server.wait_live(timeout)
    except BaseException:
        server.stop()
        raise
    return server
