"""Log encodings: protobuf (foxglove-schemas-protobuf + mcap-protobuf-support) against JSON
(orjson + JSON schemas), writing the same messages to MCAP in one process.

Two message kinds: the base pose as ``foxglove.FrameTransform`` (a schema both encodings
have), and one real per-tick state record of a go1 trot (~170 numbers; protobuf carries it as
``google.protobuf.Struct``, since a fixed .proto would need generated code per robot and
controller). Reports messages per second and the equivalent real-time factor at 500 Hz.
Needs ``pip install foxglove-schemas-protobuf mcap-protobuf-support`` for the protobuf side.
Run: ``python benchmarks/bench_log.py``.
"""

from __future__ import annotations

import io
import json
import time

import orjson
from mcap.writer import Writer

N = 20_000
RATE_HZ = 500


def sample_record() -> dict:
    from fistool.sim.runner import ScenarioRun
    from fistool.sim.scenario import load_scenario

    sc, _, _ = load_scenario("trot", ["duration_s=0.5"])

    class Keep:
        rec: dict = {}

        def start(self, meta, mjcf):  # noqa: ANN001
            pass

        def tick(self, t, r):  # noqa: ANN001
            self.rec = r

        def flush(self):
            pass

        def finish(self, s):  # noqa: ANN001
            pass

    k = Keep()
    ScenarioRun(sc).run(k)
    return k.rec


def bench_json(rec: dict) -> tuple[float, float]:
    out = []
    for kind in ("tf", "state"):
        buf = io.BytesIO()
        w = Writer(buf)
        w.start(profile="fistool", library="bench")
        sid = w.register_schema("s", "jsonschema", json.dumps({"type": "object"}).encode())
        ch = w.register_channel("/x", "json", sid)
        t0 = time.perf_counter()
        for i in range(N):
            ns = i * 2_000_000
            if kind == "tf":
                b = rec["base"]
                msg = {
                    "timestamp": {"sec": ns // 10**9, "nsec": ns % 10**9},
                    "parent_frame_id": "world",
                    "child_frame_id": "base",
                    "translation": b["pos"],
                    "rotation": b["quat"],
                }
            else:
                msg = rec
            w.add_message(ch, ns, orjson.dumps(msg), ns)
        w.finish()
        out.append(N / (time.perf_counter() - t0))
    return out[0], out[1]


def bench_protobuf(rec: dict) -> tuple[float, float]:
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
    from google.protobuf.struct_pb2 import Struct
    from mcap_protobuf.writer import Writer as PbWriter

    out = []
    for kind in ("tf", "state"):
        buf = io.BytesIO()
        w = PbWriter(buf)
        t0 = time.perf_counter()
        for i in range(N):
            ns = i * 2_000_000
            if kind == "tf":
                b = rec["base"]
                m = FrameTransform(parent_frame_id="world", child_frame_id="base")
                m.timestamp.FromNanoseconds(ns)
                p, q = b["pos"], b["quat"]
                m.translation.x, m.translation.y, m.translation.z = p["x"], p["y"], p["z"]
                m.rotation.x, m.rotation.y, m.rotation.z, m.rotation.w = (
                    q["x"],
                    q["y"],
                    q["z"],
                    q["w"],
                )
            else:
                m = Struct()
                m.update(rec)
            w.write_message("/x", m, log_time=ns, publish_time=ns)
        w.finish()
        out.append(N / (time.perf_counter() - t0))
    return out[0], out[1]


def main() -> None:
    rec = sample_record()
    print(f"{N} messages each; state record: {len(orjson.dumps(rec))} bytes as JSON")
    jt, js = bench_json(rec)
    print(
        f"JSON      FrameTransform {jt:9.0f} msg/s ({jt / RATE_HZ:5.0f}x real time)   state {js:8.0f} msg/s ({js / RATE_HZ:4.0f}x)"
    )
    try:
        pt, ps = bench_protobuf(rec)
    except ImportError as err:
        print(f"protobuf  not installed ({err})")
        return
    print(
        f"protobuf  FrameTransform {pt:9.0f} msg/s ({pt / RATE_HZ:5.0f}x real time)   state {ps:8.0f} msg/s ({ps / RATE_HZ:4.0f}x)"
    )


if __name__ == "__main__":
    main()
