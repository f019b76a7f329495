"""Load benchmark: N concurrent dashboard sessions on loopback, each moving one widget for a bounded time.

    python benchmarks/load_sessions.py                       # 10 sessions × 20 s on the ν_x slider
    python benchmarks/load_sessions.py --widget Preset       # drive the preset Select instead
    python benchmarks/load_sessions.py --server-arg=--num-threads --server-arg=4

It starts `panel serve <app>` on 127.0.0.1 itself and opens all sessions at once as a browser does
(websocket, PULL-DOC, document_ready), timing how long each waits for its document. Once all are open
and their first render has settled, each changes the widget for `--duration` s the way a released slider does (`value` and
`value_throttled` in one PATCH-DOC). The latency of one change is the time until the server's answer
settles: the last PATCH-DOC before `--quiet` s of silence (the time to its first PATCH-DOC is printed
too). It prints the median and 95th percentile over all sessions, the server's resident memory, and
whether a session was blocked: it lost its connection, a change had no answer within `--timeout` s, or
its slowest answer took longer than `--block-after` s. One session runs alone first, as the
baseline. Targets (issue 7): median ≤ 0.3 s, 95th percentile ≤ 1 s, memory bounded. Only 127.0.0.1
traffic; every loop is bounded by `--duration` and `--timeout`, and the server is stopped at the end.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import random
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import psutil
from bokeh.client.websocket import WebSocketClientConnectionWrapper
from bokeh.protocol import Protocol
from bokeh.protocol.messages.patch_doc import patch_doc
from bokeh.protocol.receiver import Receiver
from bokeh.util.token import generate_jwt_token, generate_session_id
from tornado.websocket import websocket_connect

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.servers import serve  # noqa: E402  (the test suite's server helper, from the repository root)

DOCUMENT_READY = {"kind": "MessageSent", "msg_type": "bokeh_event",
                  "msg_data": {"type": "event", "name": "document_ready", "values": {"type": "map"}}}
"""What BokehJS sends once the page has rendered; Panel's `pn.state.onload` callbacks wait for it."""


def kind(model: dict) -> str:
    """Return "Slider", "Select" or the model's own name: Panel's Select is `panel.models.widgets.CustomSelect`."""
    name = model["name"].rsplit(".", 1)[-1]
    return "Select" if name.endswith("Select") else name


def find_widget(doc_json: dict, title: str) -> dict:
    """Return the Slider or Select model (JSON object) titled `title` in a PULL-DOC reply's document."""
    found, stack = [], [doc_json]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            attributes = node.get("attributes")
            if node.get("type") == "object" and isinstance(attributes, dict) and attributes.get("title") == title:
                found.append(node)
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    widgets = [n for n in found if kind(n) in ("Slider", "Select")]
    if len(widgets) != 1:
        kinds = sorted({n["name"] for n in found})
        raise SystemExit(f"load: --widget {title!r}: expected one Slider or Select with that title, found {kinds}")
    return widgets[0]


def new_values(widget: dict, rng: random.Random, choices: list[str] | None = None):
    """Yield endless new values for `widget`: other options of a Select (or of `choices`), step-aligned
    values of a Slider."""
    a = widget["attributes"]
    if kind(widget) == "Select":
        options = choices or [o if isinstance(o, str) else o[0] for o in a["options"]]
        current = a.get("value")
        while True:
            current = rng.choice([o for o in options if o != current])
            yield current
    start, end = a["start"], a["end"]
    step = a.get("step") or (end - start) / 1000
    steps = max(1, round((end - start) / step))
    while True:
        yield round(start + rng.randint(0, steps) * step, 10)


@dataclass
class Change:
    first: float | None
    settled: float | None


@dataclass
class SessionLog:
    index: int
    opened_after: float | None = None
    changes: list[Change] = field(default_factory=list)
    error: str | None = None

    @property
    def answered(self) -> list[Change]:
        return [c for c in self.changes if c.settled is not None]

    @property
    def timeouts(self) -> int:
        return sum(c.first is None for c in self.changes)


class BokehSession:
    """One session over the Bokeh websocket protocol, as the page speaks it."""

    def __init__(self, url: str, timeout: float):
        self.url, self.timeout = url, timeout
        self.protocol = Protocol()
        self.receiver = Receiver(self.protocol)
        self.patches: asyncio.Queue[float] = asyncio.Queue()

    async def open(self, widget_title: str, timeout: float) -> dict:
        """Connect, pull the document (waiting up to `timeout` s), announce document_ready; return the widget."""
        session_id = generate_session_id()
        ws_url = self.url.replace("http://", "ws://", 1) + "/ws"
        socket = await websocket_connect(ws_url, subprotocols=["bokeh", generate_jwt_token(session_id)],
                                         max_message_size=256 * 2**20)
        self.connection = WebSocketClientConnectionWrapper(socket)
        await self._expect("ACK", timeout)  # the server sends it once the session's document exists
        await self.protocol.create("PULL-DOC-REQ").send(self.connection)
        reply = await self._expect("PULL-DOC-REPLY", timeout)
        self.widget = find_widget(reply.content["doc"], widget_title)
        self.reader = asyncio.create_task(self._read())
        await self._send([DOCUMENT_READY])
        return self.widget

    async def change(self, value, quiet: float) -> Change:
        """Set the widget to `value`; return the seconds to the server's first and last PATCH-DOC."""
        await self.settle(quiet)
        attrs = ("value", "value_throttled") if kind(self.widget) == "Slider" else ("value",)
        t0 = time.perf_counter()
        await self._send([{"kind": "ModelChanged", "model": {"id": self.widget["id"]}, "attr": attr, "new": value}
                          for attr in attrs])
        try:
            first = last = await asyncio.wait_for(self.patches.get(), self.timeout)
        except TimeoutError:
            return Change(None, None)
        deadline = t0 + self.timeout
        while time.perf_counter() < deadline:
            try:
                last = await asyncio.wait_for(self.patches.get(), quiet)
            except TimeoutError:
                break
        return Change(first - t0, last - t0)

    async def settle(self, quiet: float):
        """Wait until the server has been silent for `quiet` s (bounded by the timeout), dropping patches."""
        deadline = time.perf_counter() + self.timeout
        while time.perf_counter() < deadline:
            try:
                await asyncio.wait_for(self.patches.get(), quiet)
            except TimeoutError:
                return

    async def close(self):
        if hasattr(self, "reader"):
            self.reader.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self.reader
        if hasattr(self, "connection"):
            self.connection.close()

    async def _send(self, events: list[dict]):
        await patch_doc(patch_doc.create_header(), {}, {"events": events}).send(self.connection)

    async def _message(self):
        while True:
            fragment = await self.connection.read_message()
            if fragment is None:
                raise ConnectionError("the server closed the websocket")
            message = await self.receiver.consume(fragment)
            if message is not None:
                return message

    async def _expect(self, msgtype: str, timeout: float):
        message = await asyncio.wait_for(self._message(), timeout)
        if message.msgtype != msgtype:
            raise ConnectionError(f"expected {msgtype}, got {message.msgtype}: {message.content}")
        return message

    async def _read(self):
        while True:
            message = await self._message()
            if message.msgtype == "PATCH-DOC":
                self.patches.put_nowait(time.perf_counter())
            elif message.msgtype == "ERROR":
                raise ConnectionError(f"the server refused a change: {message.content.get('text')}")


async def open_session(session: BokehSession, log: SessionLog, args) -> None:
    """Open `session`, noting in `log` how long it took or why it failed."""
    t0 = time.perf_counter()
    try:
        session.widget = await session.open(args.widget, args.open_timeout)
        log.opened_after = time.perf_counter() - t0
    except (OSError, ConnectionError, TimeoutError) as error:
        log.error = f"open: {type(error).__name__}: {error}"


async def drive(session: BokehSession, log: SessionLog, args, deadline: float) -> None:
    """Change the session's widget every `--think` s (on average) until `deadline`."""
    rng = random.Random(args.seed + log.index)
    values = new_values(session.widget, rng, args.values)
    try:
        while time.perf_counter() < deadline:
            log.changes.append(await session.change(next(values), args.quiet))
            await asyncio.sleep(rng.uniform(0.5, 1.5) * args.think)
    except (OSError, ConnectionError, TimeoutError) as error:
        log.error = f"{type(error).__name__}: {error}"


def rss(process: psutil.Process) -> int:
    """Return the resident memory of `process` and its children, in bytes."""
    total = process.memory_info().rss
    for child in process.children(recursive=True):
        with contextlib.suppress(psutil.Error):
            total += child.memory_info().rss
    return total


async def run_phase(url: str, sessions: int, duration: float, args, server: psutil.Process):
    """Return (session logs, peak RSS): open `sessions` at once, then let all change the widget for `duration` s."""
    peak = rss(server)

    async def sample():
        nonlocal peak
        while True:
            peak = max(peak, rss(server))
            await asyncio.sleep(0.5)

    clients = [BokehSession(url, args.timeout) for _ in range(sessions)]
    logs = [SessionLog(i) for i in range(sessions)]
    sampler = asyncio.create_task(sample())
    try:
        await asyncio.gather(*(open_session(c, log, args) for c, log in zip(clients, logs)))
        # Let every session finish its first render before any change is timed: steady state, not start-up.
        await asyncio.gather(*(c.settle(1.0) for c, log in zip(clients, logs) if not log.error))
        deadline = time.perf_counter() + duration
        await asyncio.gather(*(drive(c, log, args, deadline) for c, log in zip(clients, logs) if not log.error))
    finally:
        sampler.cancel()
        for client in clients:
            await client.close()
    return logs, max(peak, rss(server))


def percentile(values: list[float], q: float) -> float:
    """Return the nearest-rank `q`-th percentile of `values`."""
    ordered = sorted(values)
    return ordered[max(0, math.ceil(q / 100 * len(ordered)) - 1)]


def summary(logs: list[SessionLog]) -> dict:
    settled = [c.settled for log in logs for c in log.answered]
    first = [c.first for log in logs for c in log.answered]
    if not settled:
        return {"n": 0}
    return {"n": len(settled), "median": statistics.median(settled), "p95": percentile(settled, 95),
            "max": max(settled), "first_median": statistics.median(first)}


def blocked_sessions(logs: list[SessionLog], block_after: float) -> list[str]:
    """Return why each blocked session counts as blocked (empty if none was)."""
    reasons = []
    for log in logs:
        slowest = max((c.settled for c in log.answered), default=None)
        if log.error:
            reasons.append(f"session {log.index}: {log.error}")
        elif not log.answered:
            reasons.append(f"session {log.index}: no change was answered")
        elif log.timeouts:
            reasons.append(f"session {log.index}: {log.timeouts} change(s) unanswered")
        elif slowest > block_after:
            reasons.append(f"session {log.index}: slowest change took {slowest:.2f} s")
    return reasons


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=10, help="concurrent sessions (default 10)")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds each session changes the widget")
    parser.add_argument("--baseline", type=float, default=5.0, help="seconds of one session alone first (0: none)")
    parser.add_argument("--widget", default="ν_x", help="title of the Slider or Select to drive (default ν_x)")
    parser.add_argument("--values", type=lambda text: text.split(","), default=None,
                        help="comma list of Select options to cycle through (default: all; an option that changes "
                             "nothing, e.g. 'custom', gets no answer and counts as blocked)")
    parser.add_argument("--app", default="app", help="what `panel serve` serves, relative to the repo (default app)")
    parser.add_argument("--think", type=float, default=0.3, help="mean pause between a session's changes, s")
    parser.add_argument("--quiet", type=float, default=0.25, help="silence that ends an answer, s")
    parser.add_argument("--timeout", type=float, default=10.0, help="an unanswered change after this is a block, s")
    parser.add_argument("--open-timeout", type=float, default=120.0, help="longest wait for a session's document, s")
    parser.add_argument("--block-after", type=float, default=5.0, help="a slower answer counts as blocked, s")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--server-arg", action="append", default=[], help="extra `panel serve` argument (repeat)")
    args = parser.parse_args(argv)
    if not (1 <= args.sessions <= 50 and 0 < args.duration <= 300 and 0 <= args.baseline <= 60):
        parser.error("need 1 ≤ --sessions ≤ 50, 0 < --duration ≤ 300, 0 ≤ --baseline ≤ 60")

    log_path = Path(tempfile.mkdtemp(prefix="slosh-load-")) / "server.log"
    server = serve(args.app, log_path=log_path, extra=tuple(args.server_arg))
    try:
        process = psutil.Process(server.process.pid)
        url = server.url(server.endpoint)
        idle = rss(process)
        print(f"server: panel serve {args.app} {' '.join(args.server_arg)} live after {server.live_after:.2f} s, "
              f"RSS {idle / 2**20:.0f} MiB; log {log_path}")
        baseline = None
        if args.baseline:
            logs, _ = asyncio.run(run_phase(url, 1, args.baseline, args, process))
            baseline = summary(logs)
            if baseline["n"]:
                print(f"alone:   {baseline['n']} changes, median {baseline['median'] * 1e3:.0f} ms "
                      f"(first patch {baseline['first_median'] * 1e3:.0f} ms), p95 {baseline['p95'] * 1e3:.0f} ms")
        before = rss(process)
        logs, peak = asyncio.run(run_phase(url, args.sessions, args.duration, args, process))
        after = rss(process)
        result = summary(logs)
        blocked = blocked_sessions(logs, args.block_after)
    finally:
        server.stop()

    counts = [len(log.answered) for log in logs]
    opened = [log.opened_after for log in logs if log.opened_after is not None]
    if opened:
        print(f"open:    {len(opened)} of {args.sessions} sessions got their document; wait median "
              f"{statistics.median(opened):.1f} s, longest {max(opened):.1f} s")
    print(f"load:    {args.sessions} sessions × {args.duration:.0f} s on {args.widget!r}: "
          f"{result['n']} answered changes (per session {min(counts)}–{max(counts)})")
    if result["n"]:
        print(f"latency: median {result['median'] * 1e3:.0f} ms (first patch {result['first_median'] * 1e3:.0f} ms), "
              f"p95 {result['p95'] * 1e3:.0f} ms, max {result['max'] * 1e3:.0f} ms   "
              f"[target: median ≤ 300 ms, p95 ≤ 1000 ms]")
    print(f"memory:  RSS idle {idle / 2**20:.0f} MiB, before load {before / 2**20:.0f} MiB, "
          f"peak {peak / 2**20:.0f} MiB, after {after / 2**20:.0f} MiB "
          f"(+{(peak - before) / 2**20 / args.sessions:.1f} MiB per session at peak)")
    print("blocked: " + ("; ".join(blocked) if blocked else "no session blocked another"))
    met = result["n"] and result["median"] <= 0.3 and result["p95"] <= 1.0 and not blocked
    print("targets: " + ("met" if met else "NOT met"))
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
