"""Analysis speed: a 60 s, 500 Hz log analysed end to end (read, metrics, figures), and reading
alone in messages per second against iterating mcap's own reader, in one process.

Run: ``python benchmarks/bench_analysis.py [LOG.mcap]`` (without a log, a 60 s go1 trot is
simulated first into a temporary folder).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    from mcap.reader import make_reader

    from fistool.analysis.report import analyze_log
    from fistool.log.frames import load_frames
    from fistool.log.record import run_and_log

    with tempfile.TemporaryDirectory() as tmp:
        if len(sys.argv) > 1:
            log = Path(sys.argv[1])
        else:
            log = Path(tmp) / "trot60.mcap"
            print("simulating a 60 s go1 trot ...", flush=True)
            run_and_log("trot", ["duration_s=60"], out=log)
        t0 = time.perf_counter()
        with open(log, "rb") as f:
            n_raw = sum(1 for _ in make_reader(f).iter_messages(log_time_order=False))
        raw = time.perf_counter() - t0
        t0 = time.perf_counter()
        frames = load_frames(log)
        read = time.perf_counter() - t0
        n = sum(len(df) for df in frames.frames.values())
        t0 = time.perf_counter()
        an = analyze_log(log, Path(tmp) / "report")
        total = time.perf_counter() - t0
        t0 = time.perf_counter()
        analyze_log(log, Path(tmp) / "report2", figures=False)
        no_fig = time.perf_counter() - t0
    print(
        f"log: {n} messages, {log.stat().st_size / 1e6 if log.exists() else 0:.0f} MB"
        if len(sys.argv) > 1
        else f"log: {n} messages"
    )
    print(f"mcap reader, iterate raw messages:  {n_raw / raw:9.0f} msg/s ({raw:.2f} s)")
    print(
        f"fistool read to DataFrames:         {n / read:9.0f} msg/s ({read:.2f} s, decode + flatten)  = {raw / read * 100:.0f} % of raw"
    )
    print(f"end to end (read, metrics, figures): {total:.2f} s   (without figures {no_fig:.2f} s)")
    print(f"gait of segment 1: {an.summary['segments'][1]['gait']}")


if __name__ == "__main__":
    main()
