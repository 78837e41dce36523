"""What watching costs the graph (issue 26). One figure a line:

live_view_step_overhead     median lockstep step of the graph while a Foxglove client is
                            connected to the live view and subscribed to what the
                            project's layout shows (config/foxglove/layout.json: the
                            markers, /tf, the position error, tensions, SANM's m0_hat and
                            every vehicle's thrust, plus /clock as server time), divided
                            by the median step while no client is connected - in one
                            run, the two alternating PHASES times (goal <= 1.1); the
                            shipped settings: the view reads the topics' live taps
                            (``live.source`` taps, ``sim.live_tap_rate`` a wall second)
live_view_step_ms_watched   median step with the client [ms]
live_view_step_ms_alone     median step without it [ms]
live_view_step_overhead_topics   the same with ``live.source`` topics (every message of the
                            topics themselves: one more DDS delivery each), in a second run
live_view_step_overhead_capped   ``live.source`` topics with ``live.max_rate`` CAPPED Hz (the
                            view keeps each topic's newest message: DDS still delivers
                            every one), in a third run
live_view_step_overhead_nice0    the first figure again with ``live.nice`` 0 (the live view
                            at the graph's priority; the shipped default is 10), in a
                            fourth run: what the lower priority buys

The graph: Group A, baseline, n = 3, the default layout (composed: one process),
no recorder, lockstep; the live view its own process (`run --live` starts it
so), the client (the `websockets` package, reading everything it gets, as the
Foxglove app does) in this one. Steps are timed from /run_status (step
counter and the wall clock of its arrival), skipping the first SETTLE s of
each phase. The machine is shared (2 cores): only the ratio of one run's
alternating phases is the figure to compare.
"""
from __future__ import annotations

import asyncio
import json
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

SCENARIO = "group_a"
PHASE_S = 6.0          # [s wall] each phase
SETTLE = 1.0           # [s wall] left out at the start of a phase
PHASES = 3             # of each kind
CAPPED = 60.0          # [Hz] live.max_rate of the second run
WATCHED = ["/sanm/markers", "/tf", "/payload/wrench_command", "/system_state", "/sanm/diagnostics",
           "/quad1/command", "/quad2/command", "/quad3/command"]


class Client:
    """A protocol client in a thread: connects, subscribes WATCHED, reads until told to stop."""

    def __init__(self, url: str) -> None:
        self.url, self.got, self.subscribed = url, 0, threading.Event()
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:
            self.error = exc
            self.subscribed.set()

    async def _main(self) -> None:
        import websockets
        async with websockets.connect(self.url, subprotocols=["foxglove.sdk.v1"], compression=None,
                                      max_queue=None) as ws:
            channels: dict[str, int] = {}
            deadline = time.monotonic() + 60
            while not set(WATCHED) <= set(channels):
                m = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
                if isinstance(m, str) and json.loads(m)["op"] == "advertise":
                    channels.update({c["topic"]: c["id"] for c in json.loads(m)["channels"]})
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": k, "channelId": channels[t]} for k, t in enumerate(WATCHED + ["/clock"], start=1)]}))
            self.subscribed.set()
            while not self._stop.is_set():
                try:
                    m = await asyncio.wait_for(ws.recv(), 0.2)
                except asyncio.TimeoutError:
                    continue
                if isinstance(m, bytes):
                    self.got += 1

    def close(self) -> None:
        self._stop.set()
        self.thread.join(timeout=10)


def phase_ms_per_step(run) -> float | None:
    """[ms wall] per step of the running graph over one phase (its first SETTLE s left
    out), or None when it did not step."""
    time.sleep(SETTLE)
    s0, w0 = run.mon.last.step, time.monotonic()
    time.sleep(PHASE_S - SETTLE)
    s1, w1 = run.mon.last.step, time.monotonic()
    return None if s1 <= s0 else (w1 - w0) / (s1 - s0) * 1e3


def measure(max_rate: float, nice: int | None = None, source: str | None = None) -> dict | None:
    """{"watched": [ms/step per phase], "alone": [...], "got": messages read}; None: failed (said why)."""
    from sanm_bringup.orchestration.live_process import LiveProcess, free_port
    from sanm_bringup.orchestration.run import GraphRun

    with tempfile.TemporaryDirectory() as tmp:
        more = (("-p", f"live.max_rate:={max_rate}") + (("-p", f"live.nice:={nice}") if nice is not None else ())
                + (("-p", f"live.source:={source}") if source is not None else ()))
        live = LiveProcess(Path(tmp) / "logs", "127.0.0.1", free_port(), more)
        run = None
        try:
            url = live.wait_ready()
            run = GraphRun(SCENARIO, "baseline", None, Path(tmp) / "logs", extra={"sim.duration": 3600.0},
                           domain=live.domain)
            run.start()
            t0 = time.monotonic()
            while (run.mon.last is None or run.mon.last.step < 400) and time.monotonic() - t0 < 300:
                time.sleep(0.1)
            if run.mon.last is None:
                print("bench_live_view: the graph did not start", file=sys.stderr)
                return None
            samples: dict[str, list[float]] = {"watched": [], "alone": []}
            got = 0
            for k in range(2 * PHASES):
                kind = "watched" if k % 2 == 0 else "alone"
                client = Client(url) if kind == "watched" else None
                if client is not None:
                    client.subscribed.wait(60)
                    if client.error is not None:
                        raise client.error
                ms = phase_ms_per_step(run)
                if client is not None:
                    client.close()
                    got += client.got
                if ms is None:
                    print(f"bench_live_view: the graph stopped stepping ({run.mon.last.message})", file=sys.stderr)
                    return None
                samples[kind].append(ms)
        finally:
            if run is not None:
                run.close()
            live.close()
    return {**samples, "got": got}


def ratio(r: dict) -> float:
    return statistics.median(r["watched"]) / statistics.median(r["alone"])


def main() -> int:
    runs = {}
    shipped = runs["shipped (taps)"] = measure(0.0)
    if shipped is None:
        return 1
    print(f"live_view_step_overhead: {ratio(shipped):.3f} x", flush=True)
    print(f"live_view_step_ms_watched: {statistics.median(shipped['watched']):.3f} ms")
    print(f"live_view_step_ms_alone: {statistics.median(shipped['alone']):.3f} ms", flush=True)
    for name, label, kw in (("topics", "live.source topics", {"source": "topics"}),
                            ("capped", f"topics, max_rate {CAPPED:g} Hz", {"source": "topics", "max_rate": CAPPED}),
                            ("nice0", "live.nice 0", {"nice": 0})):
        r = runs[label] = measure(kw.pop("max_rate", 0.0), **kw)
        if r is None:
            return 1
        print(f"live_view_step_overhead_{name}: {ratio(r):.3f} x", flush=True)
    for name, r in runs.items():
        print(f"# {name}: phases [ms/step] watched {', '.join(f'{v:.3f}' for v in r['watched'])}; "
              f"alone {', '.join(f'{v:.3f}' for v in r['alone'])}; the client read {r['got']} messages",
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
