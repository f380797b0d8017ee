"""Class-server benchmark: how many sessions ``navlab serve --per-client`` keeps at 1× real time.

    python bench/serve.py [--max-sessions 4] [--seconds 20] [--scenario lab]

One front server (app/per_client.py) runs in this process; simulated browsers connect as the
page does: ``GET /`` (the front starts a worker process and sets the session cookie), then the
page's WebSocket through the front with that cookie and the page's Origin, the camera message
a page sends first, and from then on every frame the server sends is read and decoded. For
N = 1, 2, ... sessions (one more client, one more worker per step, the earlier ones still
connected) it measures over ``--seconds`` of wall time, per session:

* the real-time factor its page sees: the advance of the sim time shown in the status line
  (``**t** 12.34 s``, read from the decoded frames) over the wall time between the two frames;
* the CPU seconds its worker process used per simulated second (``/proc/PID/stat``), the cost
  of one session independent of what else the machine runs: ``cores / that`` bounds how
  many sessions the machine could carry.

Real time is wall time by definition, so the first figure depends on whatever else runs on
the machine: run it on a quiet one. It prints one line per N and the largest N whose every
session stayed at ≥ 0.95× real time.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import http.client
import os
import re
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import msgspec  # noqa: E402
import viser  # noqa: E402
import zstandard  # noqa: E402
from viser import _messages as vm  # noqa: E402
from websockets.asyncio.client import connect  # noqa: E402
from websockets.exceptions import ConnectionClosed  # noqa: E402

from app.per_client import SESSION_COOKIE, ClassConfig, ClassServerThread  # noqa: E402

SUBPROTOCOL = f"viser-v{viser.__version__}"
SIM_TIME = re.compile(r"\*\*t\*\*\s+([0-9]+\.[0-9]+) s")
SUSTAINED_RTF = 0.95
CLOCK_TICK = os.sysconf("SC_CLK_TCK")


def camera_message() -> bytes:
    """The first message a page sends (viser lists a client once its camera is known)."""
    return msgspec.msgpack.encode(vm.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(2.0, 2.0, 8.0), fov=1.0, near=0.01, far=1000.0,
        image_height=600, image_width=800, look_at=(2.0, 2.0, 0.0),
        up_direction=(0.0, 0.0, 1.0)).as_serializable_dict())


def decode_frame(data: bytes) -> list[dict]:
    """The messages of one server → client frame (zstd-compressed msgpack)."""
    inner = int.from_bytes(data[:8], "little")
    size = int.from_bytes(data[8:16], "little")
    payload = zstandard.ZstdDecompressor().decompress(data[16:16 + size], max_output_size=inner)
    return msgspec.msgpack.decode(payload)["messages"]


def sim_times(value: object) -> list[float]:
    """Every status-line sim time in a decoded message (searched through its strings)."""
    if isinstance(value, str):
        return [float(t) for t in SIM_TIME.findall(value)]
    if isinstance(value, dict):
        return [t for v in value.values() for t in sim_times(v)]
    if isinstance(value, (list, tuple)):
        return [t for v in value for t in sim_times(v)]
    return []


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` (all its threads)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICK


def resident_mb(pid: int) -> float:
    """Resident memory of process ``pid`` in MB."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


def new_session(port: int) -> str:
    """``GET /`` as a browser: the session cookie the front sets."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=300)
    conn.request("GET", "/")
    response = conn.getresponse()
    response.read()
    cookie = response.getheader("Set-Cookie") or ""
    conn.close()
    if response.status != 303 or not cookie.startswith(SESSION_COOKIE):
        raise RuntimeError(f"the front answered {response.status}, not a new session")
    return cookie.split(";")[0]


@dataclass
class Client:
    """One simulated page: its session, and the (wall, sim) time of every status line."""

    cookie: str
    samples: list[tuple[float, float]] = field(default_factory=list)
    frames: int = 0
    received_bytes: int = 0

    async def run(self, port: int) -> None:
        async with connect(f"ws://127.0.0.1:{port}/", origin=f"http://127.0.0.1:{port}",
                           additional_headers={"Cookie": self.cookie},
                           subprotocols=[SUBPROTOCOL], max_size=None,
                           open_timeout=120) as ws:
            await ws.send(camera_message())
            with contextlib.suppress(ConnectionClosed):
                async for frame in ws:
                    now = time.monotonic()
                    self.frames += 1
                    self.received_bytes += len(frame)
                    for message in decode_frame(frame):
                        for t in sim_times(message):
                            self.samples.append((now, t))

    def rtf(self, since: float, until: float) -> float:
        """Sim seconds over wall seconds between the first and last status line in the window."""
        window = [(w, t) for w, t in self.samples if since <= w <= until]
        if len(window) < 2 or window[-1][0] <= window[0][0]:
            return 0.0
        return (window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])

    def sim_advance(self, since: float, until: float) -> float:
        window = [t for w, t in self.samples if since <= w <= until]
        return window[-1] - window[0] if len(window) >= 2 else 0.0


async def measure(front: ClassServerThread, max_sessions: int, seconds: float) -> list[dict]:
    port = front.server.port
    clients: list[Client] = []
    tasks: list[asyncio.Task] = []
    rows = []
    for n in range(1, max_sessions + 1):
        t0 = time.monotonic()
        client = Client(await asyncio.to_thread(new_session, port))
        started_s = time.monotonic() - t0
        clients.append(client)
        tasks.append(asyncio.create_task(client.run(port)))
        while not client.samples:  # its page shows the status line
            if tasks[-1].done():
                tasks[-1].result()
            await asyncio.sleep(0.1)
        await asyncio.sleep(2.0)  # settle: the new worker's first refreshes
        workers = {w.session_id: w for w in front.server.sessions.values()}
        pids = [workers[c.cookie.split("=", 1)[1]].process.pid for c in clients]
        cpu0 = [cpu_seconds(pid) for pid in pids]
        front0, since = time.process_time(), time.monotonic()
        await asyncio.sleep(seconds)
        until = time.monotonic()
        cpu = [cpu_seconds(pid) - c for pid, c in zip(pids, cpu0)]
        front_cpu = time.process_time() - front0
        rtfs = [c.rtf(since, until) for c in clients]
        per_sim = [c / max(s, 1e-9) for c, s in
                   zip(cpu, [c.sim_advance(since, until) for c in clients])]
        rss = statistics.median(resident_mb(pid) for pid in pids)
        row = {"n": n, "rtf": rtfs, "cpu_per_sim_s": statistics.median(per_sim), "rss_mb": rss,
               "front_cpu_per_s": front_cpu / (until - since), "start_s": started_s}
        rows.append(row)
        print(f"N={n}: real-time factor per session "
              f"{' '.join(f'{r:.2f}' for r in rtfs)} (min {min(rtfs):.2f}); "
              f"worker CPU {row['cpu_per_sim_s']:.2f} s per sim s (median); "
              f"front + clients {row['front_cpu_per_s']:.2f} CPU s/s; "
              f"session start {started_s:.1f} s; {rss:.0f} MB resident per worker", flush=True)
    for task in tasks:
        task.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--max-sessions", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=20.0,
                        help="wall seconds measured per N (default 20)")
    parser.add_argument("--scenario", default=None, help="scenario file (default: the lab)")
    args = parser.parse_args()
    scenario = Path(args.scenario) if args.scenario else None
    config = ClassConfig(port=0, max_sessions=args.max_sessions, idle_timeout_s=30.0,
                         scenario=scenario)
    cores = len(os.sched_getaffinity(0))
    with ClassServerThread(config) as front:
        rows = asyncio.run(measure(front, args.max_sessions, args.seconds))
    sustained = [r["n"] for r in rows if min(r["rtf"]) >= SUSTAINED_RTF]
    best = max((n for n in sustained if all(m in sustained for m in range(1, n + 1))),
               default=0)
    cost = statistics.median(r["cpu_per_sim_s"] for r in rows)
    print(f"\n{cores} cores: {best} concurrent session(s) at ≥ {SUSTAINED_RTF}× real time "
          f"(every session's page); one session costs {cost:.2f} CPU s per sim s, so "
          f"{cores} cores carry about {cores / cost:.1f} at 1× with nothing else running")
    return 0


if __name__ == "__main__":
    sys.exit(main())
