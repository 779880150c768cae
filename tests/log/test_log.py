"""MCAP logs: round trip, provenance, unfinished files, bad files, SIGINT."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from fistool.errors import LogFormatError
from fistool.log.reader import read_log
from fistool.log.record import run_and_log
from fistool.log.writer import McapSink, check_log_path
from fistool.records import RecordLayout, vector


@pytest.fixture(scope="module")
def logged(tmp_path_factory):
    out = tmp_path_factory.mktemp("logs") / "trot.mcap"
    return run_and_log("trot", ["duration_s=2.5"], out=out)


def test_round_trip_holds_every_tick_provenance_and_model(logged):
    log = read_log(logged.log_path)
    assert not log.unfinished
    state = log.messages["/state"]
    tf = log.messages["/tf"]
    assert len(state) == 1250 and len(tf) == 125  # /tf at 50 Hz
    t0, _ = state[0]
    assert t0 == 0
    records = log.records("/state")
    # log_time is simulated time.
    assert state[100][0] == pytest.approx(100 * 2_000_000, abs=10)
    rec = records[-1][1]
    for key in ("base", "joint", "foot", "cmd", "ext", "ctrl"):  # no belts in this world
        assert key in rec
    assert set(rec["foot"]) == {"LF", "RF", "LH", "RH"}
    assert len(rec["joint"]["q"]) == 12 and "x_hip" in rec["foot"]["LF"]
    assert tf[-1][1]["child_frame_id"] == "base" and tf[-1][1]["parent_frame_id"] == "world"
    meta = log.meta
    assert meta["scenario"] == "trot" and meta["robot"] == "go1" and meta["seed"] == 0
    assert "[[command]]" in meta["scenario_text"] and meta["params"]["duration_s"] == 2.5
    assert meta["versions"]["mujoco"] and meta["git_revision"]
    assert log.mjcf is not None and log.mjcf.startswith("<mujoco")
    assert log.summary is not None and log.summary["fell"] is False


def test_unfinished_log_is_read_up_to_its_last_flush(logged, tmp_path):
    data = Path(logged.log_path).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.85)])  # inside the last second's chunk
    log = read_log(cut)
    assert log.unfinished and log.summary is None
    n = len(log.messages.get("/state", []))
    assert 500 <= n < 1250  # whole flushed seconds survive
    assert log.meta["scenario"] == "trot"


def test_aborted_sink_leaves_a_readable_file(tmp_path):
    p = tmp_path / "a.mcap"
    sink = McapSink(p)
    layout = RecordLayout((*vector("base.pos", "m", "p"), *vector("base.quat", "1", "q", "wxyz")))
    sink.start({"scenario": "x"}, "<mujoco/>", layout)
    for i in range(10):
        sink.tick(i * 0.002, np.array([0.0, 0.0, i, 1.0, 0.0, 0.0, 0.0]))
    sink.flush()
    sink.abort()
    log = read_log(p)
    assert log.unfinished and len(log.messages["/state"]) == 10
    assert log.values("/state")[:, 2].tolist() == list(range(10))


def test_a_flush_writes_every_buffered_tick_and_a_file_keeps_tick_order(tmp_path):
    # Ticks reach the SDK in batches: what a flush has written is on disk (a run killed then
    # keeps it), abort() writes the rest, and in the file each tick's /state precedes its /tf.
    import shutil

    from mcap.reader import make_reader

    from fistool.log.writer import BATCH_TICKS

    p = tmp_path / "b.mcap"
    sink = McapSink(p, tf_period_s=0.01)  # a /tf every fifth tick
    layout = RecordLayout((*vector("base.pos", "m", "p"), *vector("base.quat", "1", "q", "wxyz")))
    sink.start({"scenario": "x"}, "<mujoco/>", layout)
    n_flushed = BATCH_TICKS + 7
    for i in range(n_flushed + 30):
        sink.tick(i * 0.002, np.array([0.0, 0.0, i, 1.0, 0.0, 0.0, 0.0]))
        if i == n_flushed - 1:
            sink.flush()
            shutil.copy(p, tmp_path / "killed.mcap")  # the file as a kill -9 would leave it
    sink.abort()
    killed = read_log(tmp_path / "killed.mcap")
    assert killed.values("/state")[:, 2].tolist() == list(range(n_flushed))
    log = read_log(p)
    assert log.values("/state")[:, 2].tolist() == list(range(n_flushed + 30))
    with p.open("rb") as f:
        order = [
            (ch.topic, m.log_time)
            for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
        ]
    state_times = [t for topic, t in order if topic == "/state"]
    assert state_times == sorted(state_times) and len(state_times) == n_flushed + 30
    tf_at = [k for k, (topic, _) in enumerate(order) if topic == "/tf"]
    assert len(tf_at) == (n_flushed + 30 + 4) // 5
    for k in tf_at:  # right after the /state of its own tick
        assert order[k - 1] == ("/state", order[k][1])


def test_bad_files_are_named(tmp_path):
    with pytest.raises(LogFormatError, match="no such file"):
        read_log(tmp_path / "none.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_text("hello")
    with pytest.raises(LogFormatError, match="not an MCAP file"):
        read_log(junk)
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="x")
        w.finish()
    with pytest.raises(LogFormatError, match="not a fistool log"):
        read_log(foreign)
    with pytest.raises(LogFormatError, match="is a folder"):
        check_log_path(tmp_path)
    with pytest.raises(LogFormatError, match="cannot create its folder"):
        check_log_path(junk / "x.mcap")  # parent is a file


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_log_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    with pytest.raises(LogFormatError, match="not writable"):
        check_log_path(ro / "x.mcap")


def test_sigint_finishes_the_log_cleanly(tmp_path):
    out = tmp_path / "int.mcap"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fistool.cli",
            "run",
            "scenario",
            "trot",
            "--set",
            "duration_s=60",
            "--out",
            str(out),
            "--quiet",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while time.time() < deadline:  # wait for the run to have logged something
        if out.exists() and out.stat().st_size > 200_000:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert "interrupted" in stdout
    log = read_log(out)
    assert not log.unfinished and log.summary["interrupted"] is True
    assert len(log.messages["/state"]) > 100


def test_a_write_the_sdk_could_not_make_is_an_oserror_at_the_next_flush(tmp_path):
    # Foxglove's writer logs a failed message write as a warning per message and raises only at
    # the next flush, without the cause: the sink keeps the first cause, drops the repeats, and
    # raises it as the OSError the runner and the CLI report (a full disk, for one).
    import errno
    import logging

    sink = McapSink(tmp_path / "f.mcap")
    layout = RecordLayout((*vector("base.pos", "m", "p"), *vector("base.quat", "1", "q", "wxyz")))
    sink.start({"scenario": "x"}, "<mujoco/>", layout)
    sdk = logging.getLogger("foxglove.log_sink_set")
    seen: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda r: seen.append(r.getMessage())  # type: ignore[method-assign]
    sdk.addHandler(handler)
    try:
        cause = 'McapError(Io(Os { code: 28, kind: StorageFull, message: "No space left" }))'
        for _ in range(3):
            sdk.warning("error logging message: %s", cause)
        sdk.warning("something else")

        class Failed:  # the SDK writer after a failed write
            def flush(self) -> None:
                raise RuntimeError("FoxgloveError: MCAP error: attempted another write")

        real, sink._w = sink._w, Failed()
        with pytest.raises(OSError) as err:
            sink.flush()
        sink._w = real
    finally:
        sdk.removeHandler(handler)
    assert err.value.errno == errno.ENOSPC and "No space left on device" in str(err.value)
    assert seen == ["something else"]  # the per-message repeats never reach the user


def test_the_sdk_channels_own_log_and_its_python_wrapper_write_the_same(tmp_path, monkeypatch):
    # The sink logs through the SDK's channel under its Python wrapper (cheaper); an SDK
    # without that attribute falls back to the wrapper, which must write the same messages.
    fast = run_and_log("trot", ["duration_s=0.2"], out=tmp_path / "fast.mcap")
    start = McapSink.start

    def wrapped_start(self, *a, **k):
        start(self, *a, **k)
        assert self._log_state != self._log_wrapped  # the SDK here has the channel's base
        self._log_state = self._log_wrapped

    monkeypatch.setattr(McapSink, "start", wrapped_start)
    slow = run_and_log("trot", ["duration_s=0.2"], out=tmp_path / "slow.mcap")
    a, b = (read_log(r.log_path).messages["/state"] for r in (fast, slow))
    assert len(a) == len(b) == 100
    assert [t for t, _ in a] == [t for t, _ in b]
    np.testing.assert_array_equal(
        read_log(fast.log_path).values("/state"), read_log(slow.log_path).values("/state")
    )
