"""Recording benchmark: what ``--record`` costs a headless run, how large the file grows, and how
long ``navlab replay`` takes to load a long recording.

    .venv/bin/python bench/recording.py              # seed_report, 3 pairs, 10-minute replay
    .venv/bin/python bench/recording.py --reps 1 --replay-minutes 2

1. The seed report's scenario (scenarios/seed_report.yaml: wheel + lidar odometry fused, AMCL,
   a round of goals) run to its end with ``Session.run_scenario`` with and without recording,
   in alternating pairs; CPU time (time.process_time), so other processes on the machine count
   less. Reported: the real-time factor of each (simulated s / CPU s), the slowdown of the best
   of each, and the CPU time spent inside the recorder itself (its callbacks timed directly),
   which is the steadier number on a busy machine.
2. The file's size per simulated minute.
3. A recording of ``--replay-minutes`` simulated minutes of the AMCL lab driving a round of
   goals again and again, loaded by app.replay.Recording (read, index, decode TF and the BT log)
   and shown at its middle and end: CPU seconds.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.recording import recorder as recorder_module  # noqa: E402
from core.session import Session  # noqa: E402

SCENARIO = ROOT / "scenarios" / "seed_report.yaml"
GOALS = [(4.6, 3.6, 0.0), (7.5, 1.0, -1.5708), (1.45, 1.2, 3.1416)]


class _RecorderClock:
    """Accumulates the CPU time spent in Recorder.write and its beat (bench only)."""

    def __init__(self) -> None:
        self.cpu = 0.0
        self._patched: list[tuple[str, object]] = []

    def __enter__(self) -> "_RecorderClock":
        cls = recorder_module.Recorder
        for name in ("write", "_on_beat"):
            original = getattr(cls, name)
            self._patched.append((name, original))

            def timed(self_, *args, _original=original, **kwargs):
                t0 = time.process_time()
                try:
                    return _original(self_, *args, **kwargs)
                finally:
                    self.cpu += time.process_time() - t0
            setattr(cls, name, timed)
        return self

    def __exit__(self, *exc) -> None:
        for name, original in self._patched:
            setattr(recorder_module.Recorder, name, original)


def _seed_report_run(record: Path | None) -> tuple[float, float, float]:
    """(simulated s, CPU s, recorder CPU s) of one seed-report run."""
    session = Session(SCENARIO)
    with _RecorderClock() as clock:
        if record is not None:
            session.record(record)
        t0 = time.process_time()
        session.run_scenario()
        cpu = time.process_time() - t0
        if record is not None:
            session.stop_recording()
    return session.time, cpu, clock.cpu


def _long_recording(path: Path, minutes: float) -> float:
    session = Session(ROOT / "scenarios" / "lab_amcl.yaml")
    session.record(path)
    end = minutes * 60.0
    i = 0
    while session.time < end:
        x, y, yaw = GOALS[i % len(GOALS)]
        session.go_to_pose(x, y, yaw)
        session.run_until_complete(min(120.0, end - session.time + 0.01))
        i += 1
    session.stop_recording()
    return session.time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=3, help="pairs of runs (default 3)")
    parser.add_argument("--replay-minutes", type=float, default=10.0,
                        help="simulated minutes of the replay-load recording (default 10)")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="navlab-bench-rec-"))
    plain, recorded, inside = [], [], []
    size_per_min = 0.0
    for rep in range(args.reps):
        sim, cpu, _ = _seed_report_run(None)
        plain.append(cpu)
        path = tmp / f"seed_report_{rep}.mcap"
        sim_r, cpu_r, rec_cpu = _seed_report_run(path)
        recorded.append(cpu_r)
        inside.append(rec_cpu / cpu_r)
        size_per_min = path.stat().st_size / (sim_r / 60.0)
        print(f"pair {rep + 1}: {sim:.1f} s simulated; RTF {sim / cpu:.2f} without, "
              f"{sim_r / cpu_r:.2f} with recording; recorder {100 * rec_cpu / cpu_r:.1f} % of "
              f"the recorded run's CPU", flush=True)
    best_plain, best_rec = min(plain), min(recorded)
    print(f"seed_report ({sim:.1f} s simulated): RTF {sim / best_plain:.2f} without recording, "
          f"{sim / best_rec:.2f} with (best of {args.reps}); slowdown "
          f"{100 * (best_rec / best_plain - 1):+.1f} %; recorder's own share "
          f"{100 * min(inside):.1f}..{100 * max(inside):.1f} % of CPU "
          f"(slowdown {100 * min(inside) / (1 - min(inside)):.1f} % from it)")
    print(f"MCAP size: {size_per_min / 1e6:.2f} MB per simulated minute (lz4 chunks)")
    if args.replay_minutes > 0:
        from app.replay import Recording

        path = tmp / "long.mcap"
        t0 = time.process_time()
        sim = _long_recording(path, args.replay_minutes)
        made = time.process_time() - t0
        t0 = time.process_time()
        rec = Recording(path)
        load = time.process_time() - t0
        t0 = time.process_time()
        for t in (rec.end_ns // 2, rec.end_ns):
            rec.tf_at(t)
            for topic in ("/scan", "/map", "/plan", "/particle_cloud"):
                rec.message_at(topic, t)
            rec.bt_statuses(t)
        seek = (time.process_time() - t0) / 2
        print(f"replay: {sim / 60:.1f} simulated minutes ({path.stat().st_size / 1e6:.1f} MB, "
              f"{rec.message_count()} messages, recorded in {made:.0f} s CPU) load in "
              f"{load:.2f} s CPU; one seek {1000 * seek:.0f} ms CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
