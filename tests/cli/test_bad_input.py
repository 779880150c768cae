"""Bad input through the real console script: one ``error:`` line, exit 2, never a traceback;
interrupts that keep everything; output files that are whole or absent.

``test_no_bad_input_reaches_a_traceback`` is the CI guard over the error paths: every family of
issue 16 (scenario values, ``--set``, URDF, logs, table files, disk) in one process each.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import types
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from fistool.files import atomic_path, write_text
from tests.conftest import QUAD, make_urdf

FISTOOL = str(Path(sys.executable).parent / "fistool")


def fistool(
    *args: str, cwd: Path | None = None, timeout: float = 60
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [FISTOOL, *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        stdin=subprocess.DEVNULL,
    )


def _cases(tmp: Path) -> dict[str, list[str]]:
    good = make_urdf(QUAD, abduction=True)
    files = {
        "latin1.toml": b"description = 'caf\xe9'\n",
        "nested.toml": ("a = " + "[" * 3000 + "]" * 3000).encode(),
        "dupbelts.toml": b"[[world.belts]]\nname='a'\n[[world.belts]]\nname='a'\n",
        "physics.toml": b"[rates]\nphysics_hz = 1e8\n",
        "nanpush.toml": b"[[pushes]]\nt_s = nan\nimpulse_Ns = [1.0, 0, 0]\n",
        "noise.toml": b"[sensor_noise]\njoint_pos_rad = -0.1\n",
        "nanmass.urdf": good.replace('<mass value="5.0"/>', '<mass value="nan"/>').encode(),
        "inverted.urdf": good.replace(
            'lower="-1.5" upper="1.5"', 'lower="1.5" upper="-1.5"'
        ).encode(),
        "cut.urdf": good[: len(good) // 2].encode(),
        "bomb.urdf": b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa"><!ENTITY b "&a;&a;&a;">]><robot name="&b;"/>',
        "junk.mcap": b"\x89MCAP0\r\n" + os.urandom(5000),
        "junk.npz": b"PK\x03\x04" + os.urandom(3000),
        "plain.txt": b"x",
    }
    for name, data in files.items():
        (tmp / name).write_bytes(data)
    fifo = tmp / "fifo"
    os.mkfifo(fifo)
    t = str(tmp)
    run = ["run", "scenario"]
    return {
        "non-UTF-8 scenario": [*run, f"{t}/latin1.toml"],
        "deeply nested scenario": [*run, f"{t}/nested.toml"],
        "two belts of one name": [*run, f"{t}/dupbelts.toml"],
        "physics at 1e8 Hz": [*run, f"{t}/physics.toml"],
        "a NaN push time": [*run, f"{t}/nanpush.toml"],
        "negative sensor noise": [*run, f"{t}/noise.toml"],
        "--set duration 1e400": [*run, "stand", "--set", "duration_s=1e400"],
        "--set nested": [*run, "stand", "--set", "duration_s=" + "[" * 2000],
        "--seed -1": [*run, "stand", "--seed", "-1"],
        "--set a typo": [*run, "stand", "--set", "controler.kind=stand"],
        "NaN mass": ["precompute", f"{t}/nanmass.urdf", "--out", f"{t}/x.npz"],
        "inverted limits": ["precompute", f"{t}/inverted.urdf", "--out", f"{t}/x.npz"],
        "a cut URDF": ["precompute", f"{t}/cut.urdf", "--out", f"{t}/x.npz"],
        "an entity bomb": ["precompute", f"{t}/bomb.urdf", "--out", f"{t}/x.npz"],
        "/dev/zero as URDF": ["precompute", "/dev/zero"],
        "a damaged log": ["analyze", "log", f"{t}/junk.mcap"],
        "a FIFO as log": ["analyze", "log", str(fifo)],
        "a damaged table file": ["inspect", f"{t}/junk.npz"],
        "a FIFO as table file": ["inspect", str(fifo)],
        "--out /dev/full (tables)": ["precompute", "go1", "--nodes", "5", "--out", "/dev/full"],
        "--out a FIFO (log)": [*run, "stand", "--set", "duration_s=0.1", "--out", str(fifo)],
        "--out under a file": [*run, "stand", "--out", f"{t}/plain.txt/x.mcap"],
        "a FIFO as scenario": [*run, str(fifo)],
        "a missing argument": ["analyze", "log"],
        "an unknown option": [*run, "stand", "--bogus"],
    }


def _stat(p: Path) -> tuple[int, int] | None:
    return (p.stat().st_mtime_ns, p.stat().st_size) if p.exists() else None


def test_no_bad_input_reaches_a_traceback(tmp_path):
    cases = _cases(tmp_path)
    beside_full = _stat(Path("/dev/full.npz"))  # what --out /dev/full used to write
    with ThreadPoolExecutor(2) as pool:
        results = dict(
            zip(cases, pool.map(lambda a: fistool(*a, cwd=tmp_path), cases.values()), strict=True)
        )
    bad = {
        name: (r.returncode, r.stderr[-300:])
        for name, r in results.items()
        if r.returncode != 2
        or "Traceback" in r.stderr
        or len(r.stderr.strip().splitlines()) != 1
        or not r.stderr.startswith("error: ")
    }
    assert not bad, bad
    assert _stat(Path("/dev/full.npz")) == beside_full
    # Each names its input and, where there is one, the fix.
    assert "latin1.toml: not UTF-8 text" in results["non-UTF-8 scenario"].stderr
    assert results["--set a typo"].stderr.startswith("error: --set controler.kind=stand:")
    assert "did you mean 'controller'?" in results["--set a typo"].stderr
    assert "link 'base': <mass value=\"nan\">" in results["NaN mass"].stderr
    assert "lower limit 1.5 > upper limit -1.5" in results["inverted limits"].stderr
    assert "plain.txt is a file" in results["--out under a file"].stderr


def test_ctrl_c_stops_a_suite_and_writes_the_partial_report(tmp_path):
    suite = tmp_path / "s.toml"
    suite.write_text(
        'suite = "s"\n'
        + "".join(
            f'[[runs]]\nname = "r{i}"\nscenario = "stand"\nset = ["duration_s=30"]\nexpect = ["fell = false"]\n'
            for i in range(4)
        )
    )
    out = tmp_path / "out"
    p = subprocess.Popen(
        [FISTOOL, "report", str(suite), "--out", str(out), "--jobs", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.time() + 60
    while time.time() < deadline and len(list((out / "runs").glob("*.mcap"))) < 2:
        time.sleep(0.1)  # both workers have a run going
    time.sleep(1.5)
    os.killpg(p.pid, signal.SIGINT)  # Ctrl-C reaches the whole foreground group
    stdout, stderr = p.communicate(timeout=90)
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stdout
    res = json.loads((out / "results.json").read_text())
    assert res["interrupted"] is True and res["passed"] is False
    errors = {r["name"]: r["error"] for r in res["runs"]}
    # Two runs were going and kept their logs; the two not started were never started.
    assert sum(e.startswith("interrupted at") for e in errors.values()) == 2, errors
    assert sum(e == "not run: the suite was interrupted" for e in errors.values()) == 2, errors
    assert len(list((out / "runs").glob("*.mcap"))) == 2
    assert "INTERRUPTED (0 of 4 runs finished)" in (out / "report.md").read_text()


def test_a_terminated_run_finishes_its_log(tmp_path):
    # A job scheduler's kill (SIGTERM) ends the run between ticks, as Ctrl-C does.
    from fistool.log.reader import read_log

    out = tmp_path / "term.mcap"
    p = subprocess.Popen(
        [
            FISTOOL,
            "run",
            "scenario",
            "stand",
            "--set",
            "duration_s=60",
            "--quiet",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while time.time() < deadline and not (out.exists() and out.stat().st_size > 200_000):
        time.sleep(0.1)
    p.terminate()
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 0 and "interrupted" in stdout, stderr
    log = read_log(out)
    assert not log.unfinished and not log.damaged and log.summary["interrupted"] is True


def test_ctrl_c_during_precompute_keeps_the_previous_table_file(tmp_path):
    out = tmp_path / "t.npz"
    out.write_bytes(b"previous tables")
    p = subprocess.Popen(
        [FISTOOL, "precompute", "anymal_c", "--dims", "3", "--nodes", "40", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    time.sleep(3.0)  # inside the 3D sets (a few seconds of work)
    os.killpg(p.pid, signal.SIGINT)
    _, stderr = p.communicate(timeout=60)
    *progress, last = stderr.strip().splitlines()
    assert p.returncode == 130
    assert last == "error: interrupted; files being written were not left half-written"
    assert all(re.search(r": \d+/\d+ \(\d+\.\d s\)$", line) for line in progress), progress
    assert out.read_bytes() == b"previous tables"
    assert [f.name for f in tmp_path.iterdir()] == ["t.npz"]  # no temporary left behind


def test_ctrl_c_while_the_cli_loads_is_one_line(monkeypatch, capsys):
    from fistool import entry

    class Loading(types.ModuleType):
        def __getattr__(self, name: str) -> object:
            raise KeyboardInterrupt

    monkeypatch.setitem(sys.modules, "fistool.cli", Loading("fistool.cli"))
    with pytest.raises(SystemExit) as exit_:
        entry.main()
    assert exit_.value.code == 130
    assert capsys.readouterr().err == "error: interrupted during start-up\n"


def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "summary.json"
    write_text(target, "old")
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise KeyboardInterrupt
    assert target.read_text() == "old" and [f.name for f in tmp_path.iterdir()] == ["summary.json"]
    write_text(target, "new")
    assert target.read_text() == "new" and oct(target.stat().st_mode & 0o777) != "0o600"


def test_a_full_disk_leaves_no_table_file(tmp_path, monkeypatch):
    import errno

    import numpy as np

    from fistool import FISParams, load_robot, precompute, save_tables
    from fistool.errors import TableFileError

    tables = precompute(load_robot("go1"), FISParams(n_nodes=5))

    def full(*a: object, **k: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", full)
    with pytest.raises(TableFileError, match="No space left on device; nothing was written"):
        save_tables(tables, tmp_path / "t.npz")
    assert list(tmp_path.iterdir()) == []


def test_a_table_file_with_wrongly_typed_provenance_is_inconsistent(tmp_path):
    import io
    import zipfile

    import numpy as np

    good = tmp_path / "t.npz"
    assert fistool("precompute", "go1", "--nodes", "5", "--out", str(good)).returncode == 0
    with zipfile.ZipFile(good) as z:
        files = {n: z.read(n) for n in z.namelist()}
    meta = json.loads(str(np.load(io.BytesIO(files["meta.npy"]))))
    meta["packages"]["fistool"] = 3
    buf = io.BytesIO()
    np.save(buf, np.array(json.dumps(meta)))
    files["meta.npy"] = buf.getvalue()
    bad = tmp_path / "bad.npz"
    with zipfile.ZipFile(bad, "w") as z:
        for n, b in files.items():
            z.writestr(n, b)
    r = fistool("inspect", str(bad))
    assert r.returncode == 2 and "inconsistent table file (meta.packages = " in r.stderr
