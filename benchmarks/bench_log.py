"""Log encodings of the per-tick record: size per simulated minute and cost per tick.

The records of a real 20 s go1 run (utility controller: the largest record) are collected once,
then written to MCAP (zstd chunks, flushed every simulated second as the runner does) in each
encoding, in this process:

- ``json``: the record as nested dicts, orjson (the encoding fistool used before the typed
  record; the dicts are built before the clock starts);
- ``protobuf``: the fixed-layout protobuf of :mod:`fistool.log.encoding` (what fistool writes).

Prints MB per simulated minute, microseconds per tick (encode + write + flush), and the decode
time of the whole log back to a ``(ticks, columns)`` array.
Run: ``python benchmarks/bench_log.py [SECONDS]`` (default 20).
"""

from __future__ import annotations

import io
import json
import sys
import time
from typing import Any

import numpy as np
import orjson
from mcap.writer import CompressionType, Writer


def collect(seconds: float) -> tuple[Any, list[tuple[float, np.ndarray]]]:
    from fistool.sim.runner import ScenarioRun
    from fistool.sim.scenario import load_scenario

    sc, _, _ = load_scenario("speed-ramp-mu60", [f"duration_s={seconds}"], robot="go1")

    class Keep:
        def start(self, meta: dict, mjcf: str, layout: Any) -> None:
            self.layout, self.ticks = layout, []

        def tick(self, t: float, r: np.ndarray) -> None:
            self.ticks.append((t, r.copy()))

        def flush(self) -> None: ...

        def finish(self, s: dict) -> None: ...

    k = Keep()
    ScenarioRun(sc).run(k)
    return k.layout, k.ticks


def write(ticks: list[tuple[float, np.ndarray]], encode: Any, encoding: str) -> tuple[int, float]:
    buf = io.BytesIO()
    w = Writer(buf, compression=CompressionType.ZSTD, chunk_size=4 * 1024 * 1024)
    w.start(profile="fistool", library="bench")
    sid = w.register_schema("s", "jsonschema", json.dumps({"type": "object"}).encode())
    ch = w.register_channel("/state", encoding, sid)
    next_flush = 1.0
    t0 = time.perf_counter()
    for t, v in ticks:
        ns = int(round(t * 1e9))
        w.add_message(ch, ns, encode(v), ns)
        if t >= next_flush:
            w.flush()
            next_flush += 1.0
    w.finish()
    return len(buf.getvalue()), time.perf_counter() - t0


def main() -> None:
    from fistool.log.encoding import TickEncoder, decode_payloads

    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    layout, ticks = collect(seconds)
    n = len(ticks)
    enc = TickEncoder(layout)
    print(f"{n} ticks of a go1 utility run, {layout.size} values per record")
    rows = {}
    dicts = {id(v): layout.unflatten(v) for _, v in ticks}  # built beforehand: not timed
    rows["json"] = write(ticks, lambda v: orjson.dumps(dicts[id(v)]), "json")
    rows["protobuf"] = write(ticks, enc.encode, "protobuf")
    for name, (size, wall) in rows.items():
        mb_min = size / 1e6 * 60 / seconds
        print(
            f"{name:9s} {mb_min:6.1f} MB per simulated minute   {wall / n * 1e6:6.1f} us per tick"
        )
    payloads = [enc.encode(v) for _, v in ticks]
    t0 = time.perf_counter()
    decode_payloads(layout, payloads)
    print(f"decode {n} protobuf records to an array: {(time.perf_counter() - t0) * 1e3:.1f} ms")
    print(
        "(json's time excludes building its nested dict; the runner's record build is in bench_sim)"
    )


if __name__ == "__main__":
    main()
