"""Census of bad input: how the CLI answers about 300 generated bad inputs, family by family.

    python benchmarks/bad_input_census.py [--root SRC] [--jobs N] [--family F ...] [--verbose]

Every case runs the real CLI in its own process (``python -m fistool.cli``, with ``--root`` put
first on ``PYTHONPATH`` so an older checkout can be measured with the same cases) under a time
bound, and is classified as:

- ``clean``: exit 2 with one ``error:`` line (the contract), or the outcome the case expects
  (exit 0 for a valid input, 130 for an interrupt);
- ``traceback``: a Python traceback on stderr;
- ``hang``: no answer within the bound;
- ``accepted``: exit 0 on nonsense (the input was simulated or written as if valid);
- ``lost``: data lost or changed without a word (a damaged log analysed as good, an output
  file left empty, a log that cannot be read after an interrupt);
- ``messy``: an error, but not one line (click's usage box, several lines).

The cases are the families of issue 16: scenario TOML, ``--set``, URDF, MCAP damage, table
files, signals, disk, plus command-line options out of range.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

CLASSES = ("clean", "traceback", "hang", "accepted", "lost", "messy")


@dataclass
class Case:
    family: str
    name: str
    argv: list[str]
    expect: str = "error"  # "error", "ok", or "custom" (check decides)
    timeout_s: float = 90.0
    check: Callable[[subprocess.CompletedProcess[str]], str] | None = None
    run: Callable[[Case, dict[str, str]], tuple[int, str, str] | None] | None = None
    notes: list[str] = field(default_factory=list)


def classify(case: Case, rc: int | None, out: str, err: str) -> str:
    if rc is None:
        return "hang"
    if "Traceback (most recent call last)" in err:
        return "traceback"
    if case.check is not None:
        return case.check(subprocess.CompletedProcess([], rc, out, err))
    lines = [ln for ln in err.strip().splitlines() if ln.strip() and not ln.startswith("warning:")]
    if rc == 0:
        return "clean" if case.expect == "ok" else "accepted"
    if rc == 2 and len(lines) == 1 and lines[0].startswith("error: "):
        return "clean"
    return "messy"


def run_case(case: Case, env: dict[str, str], cwd: str) -> tuple[str, str]:
    if case.run is not None:
        res = case.run(case, env)
        if res is None:
            return "hang", ""
        rc, out, err = res
    else:
        try:
            p = subprocess.run(
                [sys.executable, "-m", "fistool.cli", *case.argv],
                capture_output=True,
                text=True,
                env=env,
                cwd=cwd,
                timeout=case.timeout_s,
                stdin=subprocess.DEVNULL,
            )
            rc, out, err = p.returncode, p.stdout, p.stderr
        except subprocess.TimeoutExpired:
            return "hang", ""
    cls = classify(case, rc, out, err)
    return cls, (err.strip().splitlines() or [""])[-1][:160]


# --------------------------------------------------------------------------------------------
# Families


def scenario_cases(tmp: Path) -> list[Case]:
    """Scenario files: each value the issue lists, plus NaN and inf in every float field."""
    cases: list[Case] = []

    def scen(name: str, text: str, expect: str = "error") -> None:
        p = tmp / f"scen-{len(cases)}.toml"
        p.write_text(text if "duration_s" in text else f"duration_s = 0.2\n{text}")
        cases.append(
            Case(
                "scenario TOML",
                name,
                [
                    "run",
                    "scenario",
                    str(p),
                    "--quiet",
                    "--out",
                    str(tmp / f"scen-{len(cases)}.mcap"),
                ],
                expect,
            )
        )

    raw = tmp / "latin1.toml"
    raw.write_bytes(b"duration_s = 0.2\ndescription = 'caf\xe9'\n")
    cases.append(Case("scenario TOML", "non-UTF-8", ["run", "scenario", str(raw), "--quiet"]))
    scen("nested arrays", "a = " + "[" * 3000 + "]" * 3000)
    scen("nested tables", "a = " + "{b = " * 600 + "1" + "}" * 600)
    scen("1 MB description", "description = '" + "x" * (1 << 20) + "'")
    scen("duration 1e400", "duration_s = 1e400")
    scen("duration 1e-9", "duration_s = 1e-9")
    scen("duration 1e12", "duration_s = 1e12")
    scen("seed -1", "seed = -1")
    scen("physics 1e8 Hz", "[rates]\nphysics_hz = 1e8\ncontrol_hz = 1e5")
    scen("two belts same name", "[[world.belts]]\nname='a'\n[[world.belts]]\nname='a'")
    scen(
        "two boards same name",
        "[[world.boards]]\nx_range_m=[0,1]\ny_range_m=[0,1]\n"
        "[[world.boards]]\nx_range_m=[0,1]\ny_range_m=[0,1]",
    )
    scen("negative noise", "[sensor_noise]\njoint_pos_rad = -0.1")
    scen("min_speed nan", "[controller]\nkind='utility'\n[controller.utility]\nmin_speed_mps = nan")
    scen("negative ramp", "command_ramp_s = -1")
    scen("negative start delay", "[controller]\nstart_delay_s = -1")
    scen("early_contact_phase 5", "[controller]\nearly_contact_phase = 5")
    scen("solver_iterations 0", "[sim]\nsolver_iterations = 0")
    scen("solver_iterations -3", "[sim]\nsolver_iterations = -3")
    scen("negative timeconst", "[sim]\ncontact_timeconst_s = -0.01")
    scen("fall frac -1", "[fall]\nmin_height_frac = -1")
    scen("fall frac nan", "[fall]\nmin_height_frac = nan")
    scen("world.mu -1", "[world]\nmu = -1")
    scen("push time nan", "[[pushes]]\nt_s = nan\nimpulse_Ns = [1.0, 0, 0]")
    scen("push duration nan", "[[pushes]]\nt_s = 0.1\nimpulse_Ns = [1.0, 0, 0]\nduration_s = nan")
    scen("rates nan", "[rates]\ncontrol_hz = nan")
    scen("leash stiffness inf", "[leash]\nstiffness_Npm = inf")
    scen("command nan", "[[command]]\nt_s = 0\nvx_mps = nan")
    scen("belt speed inf", "[[world.belts]]\nspeed = [{t_s = 0, speed_mps = inf}]")
    scen("valid file", "description = 'fine'", expect="ok")
    # NaN and inf in every float field of the scenario tree, walked from the dataclasses.
    for key in float_keys():
        for v in ("nan", "inf"):
            scen(f"{key} = {v}", _assign(key, v))
    return cases


def float_keys() -> list[str]:
    """Dotted keys of every float field (tables and first array items) of a scenario."""
    import dataclasses
    import types
    import typing

    from fistool.sim.scenario import Scenario

    def floats(tp: object) -> bool:
        args = typing.get_args(tp)
        if typing.get_origin(tp) is typing.Annotated:
            return floats(args[0])
        if typing.get_origin(tp) in (typing.Union, types.UnionType):
            return any(floats(a) for a in args)
        return tp is float

    out: list[str] = []

    def walk(cls: type, prefix: str) -> None:
        hints = typing.get_type_hints(cls, include_extras=True)
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            tp = hints[f.name]
            key = f"{prefix}{f.name}"
            inner = [a for a in typing.get_args(tp) if a is not type(None)]
            if dataclasses.is_dataclass(tp):
                walk(tp, key + ".")  # type: ignore[arg-type]
            elif inner and dataclasses.is_dataclass(inner[0]):
                walk(inner[0], key + ".")
            elif typing.get_origin(tp) is tuple and inner and dataclasses.is_dataclass(inner[0]):
                walk(inner[0], key + "[0].")
            elif floats(tp):
                out.append(key)

    walk(Scenario, "")
    return out


_MINIMAL = {  # the required fields of array items, so that only the key under test is wrong
    "command[0]": "t_s = 0",
    "world.belts[0]": "",
    "world.boards[0]": "x_range_m = [0, 1]\ny_range_m = [0, 1]",
    "pushes[0]": "t_s = 0.1\nimpulse_Ns = [1.0, 0.0, 0.0]",
    "world.belts[0].speed[0]": "t_s = 0\nspeed_mps = 0.1",
}


def _assign(key: str, value: str) -> str:
    if "[0]" in key:
        head, _, leaf = key.rpartition(".")
        table = head.replace("[0]", "")
        base = _MINIMAL.get(head, "")
        if head == "world.belts[0].speed[0]":
            return f"[[world.belts]]\n[[world.belts.speed]]\n{base}\n{leaf} = {value}".replace(
                f"\n{leaf} = 0.1\n{leaf}", f"\n{leaf}"
            )
        lines = [ln for ln in base.splitlines() if not ln.startswith(f"{leaf} ")]
        return f"[[{table}]]\n" + "\n".join([*lines, f"{leaf} = {value}"])
    head, _, leaf = key.rpartition(".")
    if head:
        extra = "\nleg = 'RH'" if head == "injury" else ""
        if head == "controller.utility":
            extra = ""
        return f"[{head}]{extra}\n{leaf} = {value}"
    return f"{leaf} = {value}"


def set_cases(tmp: Path) -> list[Case]:
    sets = [
        "duration_s",
        "=5",
        "duration_s=",
        "a..b=1",
        "controller=3",
        "controller.kind=jump",
        "duration_s=[[[[",
        "pushes={",
        "x" * 5000 + "=1",
        "duration_s=1e400",
        "seed=-1",
        "controler.kind=stand",
        "duration_s=nan",
        "duration_s=abc",
        "rates.physics_hz=1e8",
        "world.belts=[{name='a'},{name='a'}]",
        "pushes=[{t_s=nan, impulse_Ns=[1,0,0]}]",
        "sensor_noise.base_vel_mps=-1",
        "controller.utility.fis_nodes=2",
        "controller.balance.friction_margin=0",
        "world.mu=inf",
        "sim.solver_iterations=0",
        "duration_s=" + "[" * 2000,
        "fall.min_height_frac=2",
        "command_ramp_s=-0.5",
    ]
    cases = [
        Case(
            "--set",
            s[:40],
            ["run", "scenario", "stand", "--quiet", "--set", s, "--out", str(tmp / f"set{i}.mcap")],
        )
        for i, s in enumerate(sets)
    ]
    cases.append(
        Case(
            "--set",
            "--seed -1",
            [
                "run",
                "scenario",
                "stand",
                "--seed",
                "-1",
                "--quiet",
                "--out",
                str(tmp / "seed.mcap"),
            ],
        )
    )
    cases.append(
        Case(
            "--set",
            "valid",
            [
                "run",
                "scenario",
                "stand",
                "--set",
                "duration_s=0.2",
                "--quiet",
                "--out",
                str(tmp / "ok.mcap"),
            ],
            "ok",
        )
    )
    return cases


def urdf_cases(tmp: Path) -> list[Case]:

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from conftest import QUAD, make_urdf  # the test suite's generated box quadruped

    good = make_urdf(QUAD, abduction=True)
    cases: list[Case] = []

    def urdf(name: str, data: bytes | str, expect: str = "error") -> None:
        p = tmp / f"u{len(cases)}.urdf"
        p.write_bytes(data.encode() if isinstance(data, str) else data)
        cases.append(
            Case(
                "URDF",
                name,
                ["precompute", str(p), "--nodes", "5", "--out", str(tmp / f"u{len(cases)}.npz")],
                expect,
            )
        )

    urdf("valid", good, "ok")
    rng = random.Random(1)
    for _ in range(12):
        cut = rng.randrange(1, len(good))
        urdf(f"cut at byte {cut}", good[:cut])
    urdf("non-UTF-8", good.replace('name="box"', 'name="b\udcff"').encode(errors="surrogateescape"))
    urdf("latin-1 name", good.replace('name="box"', 'name="bo\xe9"').encode("latin-1"))
    bomb = (
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
        + "".join(f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8))
        + ']><robot name="&i;"/>'
    )
    urdf("entity bomb", bomb)
    urdf(
        "external entity",
        '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        '<robot name="&x;"/>',
    )
    urdf("empty", "")
    urdf("binary garbage", bytes(rng.randrange(256) for _ in range(4000)))
    urdf("not a robot", "<html><body>hi</body></html>")
    urdf("NaN mass", good.replace('<mass value="5.0"/>', '<mass value="nan"/>'))
    urdf("negative mass", good.replace('<mass value="5.0"/>', '<mass value="-5"/>'))
    urdf("inverted limits", good.replace('lower="-1.5" upper="1.5"', 'lower="1.5" upper="-1.5"'))
    urdf("effort 1e308", good.replace('effort="20"', 'effort="1e308"'))
    urdf("effort 0", good.replace('effort="20"', 'effort="0"'))
    urdf("effort nan", good.replace('effort="20"', 'effort="nan"'))
    urdf("foot link removed", good.replace('<link name="FL_foot">', '<link name="FL_fooot">'))
    cases.append(Case("URDF", "a folder", ["precompute", str(tmp), "--nodes", "5"]))
    cases.append(
        Case("URDF", "/dev/zero", ["precompute", "/dev/zero", "--nodes", "5"], timeout_s=30)
    )
    return cases


def mcap_cases(tmp: Path, env: dict[str, str], cwd: str) -> list[Case]:
    log = tmp / "good.mcap"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "fistool.cli",
            "run",
            "scenario",
            "stand",
            "--set",
            "duration_s=2.5",
            "--quiet",
            "--out",
            str(log),
        ],
        env=env,
        cwd=cwd,
        check=True,
        capture_output=True,
    )
    subprocess.run(
        [
            sys.executable,
            "-m",
            "fistool.cli",
            "analyze",
            "log",
            str(log),
            "--out",
            str(tmp / "good"),
            "--no-figures",
        ],
        env=env,
        cwd=cwd,
        check=True,
        capture_output=True,
    )
    base = _core(json.loads((tmp / "good" / "summary.json").read_text()))
    data = log.read_bytes()
    rng = random.Random(2)
    cases: list[Case] = []

    def damaged(name: str, blob: bytes) -> None:
        p = tmp / f"m{len(cases)}.mcap"
        p.write_bytes(blob)
        out = tmp / f"m{len(cases)}"

        def check(r: subprocess.CompletedProcess[str]) -> str:
            if r.returncode == 2:
                lines = r.stderr.strip().splitlines()
                return "clean" if len(lines) == 1 and lines[0].startswith("error:") else "messy"
            if r.returncode != 0:
                return "messy"
            if "damaged" in r.stderr or "unfinished" in r.stderr:
                return "clean"  # read, with the damage said
            s = _core(json.loads((out / "summary.json").read_text()))
            return "clean" if s == base else "lost"

        cases.append(
            Case(
                "MCAP damage",
                name,
                ["analyze", "log", str(p), "--out", str(out), "--no-figures"],
                "custom",
                check=check,
            )
        )

    for _ in range(40):
        pos, bit = rng.randrange(len(data)), 1 << rng.randrange(8)
        d = bytearray(data)
        d[pos] ^= bit
        damaged(f"bit {bit} at byte {pos}", bytes(d))
    for frac in (0.3, 0.6, 0.999):
        damaged(f"cut at {frac:.0%}", data[: int(len(data) * frac)])
    damaged("zeroed 4 KB", data[:100_000] + bytes(4096) + data[104_096:])
    damaged("empty", b"")
    damaged("magic only", data[:8])
    cases.append(Case("MCAP damage", "/dev/zero", ["analyze", "log", "/dev/zero"], timeout_s=30))
    cases.append(Case("MCAP damage", "a folder", ["analyze", "log", str(tmp)]))
    return cases


def _core(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in ("log", "warnings", "damaged")}


def table_cases(tmp: Path, env: dict[str, str], cwd: str) -> list[Case]:
    import zipfile

    good = tmp / "t.npz"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "fistool.cli",
            "precompute",
            "go1",
            "--nodes",
            "5",
            "--out",
            str(good),
        ],
        env=env,
        cwd=cwd,
        check=True,
        capture_output=True,
    )
    data = good.read_bytes()
    rng = random.Random(3)
    cases: list[Case] = []

    def table(name: str, blob: bytes, expect: str = "error") -> None:
        p = tmp / f"t{len(cases)}.npz"
        p.write_bytes(blob)
        cases.append(Case("table files", name, ["inspect", str(p)], expect))

    for _ in range(10):
        pos = rng.randrange(len(data))
        d = bytearray(data)
        d[pos] ^= 0x20
        # A flip the zip's CRC or numpy's header catches is an error; one in unused padding
        # is harmless, so either answer is fine as long as it is clean.
        cases.append(Case("table files", f"flip at {pos}", [], "custom"))
        p = tmp / f"t{len(cases)}.npz"
        p.write_bytes(bytes(d))
        cases[-1].argv = ["inspect", str(p)]
        cases[-1].check = lambda r: (
            "clean"
            if r.returncode == 0 or (r.returncode == 2 and r.stderr.count("\n") <= 1)
            else "messy"
        )
    table("truncated", data[: len(data) // 2])
    table("empty", b"")
    table("not a zip", b"hello")

    def rewrite(name: str, edit: Callable[[dict], None]) -> None:
        with zipfile.ZipFile(good) as z:
            files = {n: z.read(n) for n in z.namelist()}
        import io

        import numpy as np

        meta = json.loads(str(np.load(io.BytesIO(files["meta.npy"]), allow_pickle=False)))
        edit(meta)
        buf = io.BytesIO()
        np.save(buf, np.array(json.dumps(meta)))
        files["meta.npy"] = buf.getvalue()
        p = tmp / f"t{len(cases)}.npz"
        with zipfile.ZipFile(p, "w") as z:
            for n, b in files.items():
                z.writestr(n, b)
        cases.append(Case("table files", name, ["inspect", str(p)]))

    rewrite("package version an integer", lambda m: m["packages"].update(fistool=3))
    rewrite("packages a list", lambda m: m.update(packages=[1, 2]))
    rewrite("params missing", lambda m: m.pop("params"))
    rewrite("legs a number", lambda m: m.update(legs=4))
    rewrite("version 99", lambda m: m.update(version=99))
    cases.append(Case("table files", "a folder", ["inspect", str(tmp)]))
    cases.append(Case("table files", "/dev/zero", ["inspect", "/dev/zero"], timeout_s=30))
    return cases


def option_cases(tmp: Path) -> list[Case]:
    """Command-line options outside their range (the log is made by the MCAP family)."""
    log = str(tmp / "good.mcap")
    return [
        Case("options", "--nodes 100000", ["precompute", "go1", "--nodes", "100000"], timeout_s=60),
        Case("options", "--mu nan", ["precompute", "go1", "--mu", "nan"]),
        Case("options", "--fz-max inf", ["precompute", "go1", "--fz-max", "inf"]),
        Case("options", "--sweep-limit -1", ["precompute", "go1", "--sweep-limit", "-1"]),
        Case(
            "options",
            "--start nan",
            ["analyze", "log", log, "--start", "nan", "--no-figures", "--out", str(tmp / "o1")],
        ),
        Case(
            "options",
            "--end -5",
            ["analyze", "log", log, "--end", "-5", "--no-figures", "--out", str(tmp / "o2")],
        ),
        Case("options", "--jobs 0", ["report", "smoke", "--jobs", "0", "--out", str(tmp / "j0")]),
        Case("options", "--jobs -1", ["report", "smoke", "--jobs", "-1", "--out", str(tmp / "j1")]),
        Case("options", "--controller jump", ["run", "scenario", "stand", "--controller", "jump"]),
        Case("options", "missing argument", ["analyze", "log"]),
        Case("options", "unknown option", ["run", "scenario", "stand", "--bogus"]),
    ]


def _interrupt(
    argv: list[str],
    wait_for: Callable[[], bool],
    cwd: str,
    after_s: float = 0.0,
    sig: int = signal.SIGINT,
):
    def run(case: Case, env: dict[str, str]) -> tuple[int, str, str] | None:
        p = subprocess.Popen(
            [sys.executable, "-m", "fistool.cli", *argv],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        t0 = time.time()
        while time.time() - t0 < 120 and not wait_for():
            time.sleep(0.05)
        time.sleep(after_s)
        os.killpg(p.pid, sig)  # Ctrl-C reaches the whole foreground group
        try:
            out, err = p.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            p.kill()
            return None
        return p.returncode, out, err

    return run


def signal_cases(tmp: Path, cwd: str) -> list[Case]:
    cases: list[Case] = []
    log = tmp / "int.mcap"

    def kept(path: Path, finished: bool) -> Callable[[subprocess.CompletedProcess[str]], str]:
        """The run's log is readable (and, with ``finished``, has its summary and footer)."""

        def check(r: subprocess.CompletedProcess[str]) -> str:
            from fistool.log.reader import read_log

            try:
                d = read_log(path)
            except Exception:  # noqa: BLE001
                return "lost"
            if finished:
                return "clean" if d.summary is not None and not d.unfinished else "lost"
            return "clean" if d.messages.get("/state") and r.returncode in (0, 130) else "lost"

        return check

    cases.append(
        Case(
            "signals",
            "Ctrl-C during a run",
            [],
            "custom",
            check=kept(log, finished=False),
            run=_interrupt(
                ["run", "scenario", "trot", "--set", "duration_s=60", "--quiet", "--out", str(log)],
                lambda: log.exists() and log.stat().st_size > 300_000,
                cwd,
            ),
        )
    )
    log2 = tmp / "term.mcap"

    cases.append(
        Case(
            "signals",
            "SIGTERM during a run",
            [],
            "custom",
            check=kept(log2, finished=True),
            run=_interrupt(
                [
                    "run",
                    "scenario",
                    "trot",
                    "--set",
                    "duration_s=60",
                    "--quiet",
                    "--out",
                    str(log2),
                ],
                lambda: log2.exists() and log2.stat().st_size > 300_000,
                cwd,
                sig=signal.SIGTERM,
            ),
        )
    )
    cases.append(
        Case(
            "signals",
            "Ctrl-C during start-up (imports)",
            [],
            "custom",
            check=lambda r: "clean" if r.returncode == 130 else "messy",
            run=_interrupt(["run", "scenario", "trot"], lambda: True, cwd, 0.3),
        )
    )
    cases.append(
        Case(
            "signals",
            "Ctrl-C during precompute",
            [],
            "custom",
            check=lambda r: (
                "clean"
                if r.returncode == 130 and not (tmp / "pc.npz").exists()
                else ("lost" if (tmp / "pc.npz").exists() else "messy")
            ),
            run=_interrupt(
                [
                    "precompute",
                    "anymal_c",
                    "--nodes",
                    "40",
                    "--dims",
                    "3",
                    "--out",
                    str(tmp / "pc.npz"),
                ],
                lambda: True,
                cwd,
                4.0,
            ),
        )
    )
    suite = tmp / "suite.toml"
    suite.write_text(
        'suite = "s"\n'
        + "".join(
            f'[[runs]]\nname = "r{i}"\nscenario = "trot"\nset = ["duration_s=20"]\nexpect = ["fell = false"]\n'
            for i in range(4)
        )
    )
    out = tmp / "suite-out"

    def suite_stopped(r: subprocess.CompletedProcess[str]) -> str:
        res = out / "results.json"
        if r.returncode != 130:
            return "messy"
        if not res.exists():
            return "lost"
        j = json.loads(res.read_text())
        done = [x for x in j.get("runs", []) if x.get("summary")]
        return "clean" if j.get("interrupted") and len(done) < 4 else "lost"

    cases.append(
        Case(
            "signals",
            "Ctrl-C during a suite",
            [],
            "custom",
            check=suite_stopped,
            run=_interrupt(
                ["report", str(suite), "--out", str(out), "--jobs", "2"],
                lambda: any((out / "runs").glob("*.mcap")),
                cwd,
                3.0,
            ),
        )
    )
    return cases


def disk_cases(tmp: Path) -> list[Case]:
    fifo = tmp / "fifo"
    os.mkfifo(fifo)
    afile = tmp / "plain.txt"
    afile.write_text("x")
    cases = [
        Case(
            "disk",
            "precompute --out /dev/full",
            ["precompute", "go1", "--nodes", "5", "--out", "/dev/full"],
        ),
        Case(
            "disk",
            "precompute --out under a file",
            ["precompute", "go1", "--nodes", "5", "--out", str(afile / "t.npz")],
        ),
        Case(
            "disk",
            "run --out /dev/full",
            [
                "run",
                "scenario",
                "stand",
                "--set",
                "duration_s=0.2",
                "--quiet",
                "--out",
                "/dev/full",
            ],
        ),
        Case(
            "disk",
            "run --out a FIFO",
            ["run", "scenario", "stand", "--set", "duration_s=0.2", "--quiet", "--out", str(fifo)],
            timeout_s=30,
        ),
        Case(
            "disk",
            "run --out under a file",
            ["run", "scenario", "stand", "--quiet", "--out", str(afile / "x.mcap")],
        ),
        Case("disk", "run scenario a FIFO", ["run", "scenario", str(fifo)], timeout_s=30),
        Case("disk", "run scenario /dev/zero", ["run", "scenario", "/dev/zero"], timeout_s=30),
        Case(
            "disk",
            "analyze --out /dev/full",
            ["analyze", "log", str(tmp / "good.mcap"), "--out", "/dev/full"],
        ),
        Case("disk", "analyze a FIFO", ["analyze", "log", str(fifo)], timeout_s=30),
        Case("disk", "report --out /dev/full", ["report", "smoke", "--out", "/dev/full"]),
        Case("disk", "inspect a FIFO", ["inspect", str(fifo)], timeout_s=30),
        Case(
            "disk",
            "precompute --plot --out /dev/full",
            ["precompute", "go1", "--nodes", "5", "--plot", "--out", "/dev/full"],
        ),
    ]

    def not_written(r: subprocess.CompletedProcess[str]) -> str:
        if r.returncode == 0:
            return "accepted"
        lines = r.stderr.strip().splitlines()
        if Path("/dev/full.npz").exists():
            Path("/dev/full.npz").unlink()
            return "lost"
        return "clean" if r.returncode == 2 and len(lines) == 1 else "messy"

    cases[0].check = not_written
    cases[-1].check = not_written
    return cases


# --------------------------------------------------------------------------------------------


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--family", action="append", default=None)
    ap.add_argument("--verbose", action="store_true")
    a = ap.parse_args()
    env = {**os.environ, "PYTHONPATH": a.root, "MPLBACKEND": "Agg"}
    env.pop("FISTOOL_NO_CACHE", None)
    tmp = Path(tempfile.mkdtemp(prefix="census-"))
    cwd = str(tmp)
    fams: dict[str, Callable[[], list[Case]]] = {
        "scenario": lambda: scenario_cases(tmp),
        "set": lambda: set_cases(tmp),
        "urdf": lambda: urdf_cases(tmp),
        "mcap": lambda: mcap_cases(tmp, env, cwd),
        "tables": lambda: table_cases(tmp, env, cwd),
        "signals": lambda: signal_cases(tmp, cwd),
        "disk": lambda: disk_cases(tmp),
        "options": lambda: option_cases(tmp),
    }
    chosen = a.family or list(fams)
    cases = [c for f in chosen for c in fams[f]()]
    serial = [c for c in cases if c.family == "signals"]  # timing-sensitive: alone
    parallel = [c for c in cases if c.family != "signals"]
    results: list[tuple[Case, str, str]] = []
    t0 = time.time()
    with ThreadPoolExecutor(a.jobs) as pool:
        for c, (cls, last) in zip(
            parallel, pool.map(lambda c: run_case(c, env, cwd), parallel), strict=True
        ):
            results.append((c, cls, last))
    for c in serial:
        results.append((c, *run_case(c, env, cwd)))
    table: dict[str, Counter[str]] = {}
    for c, cls, last in results:
        table.setdefault(c.family, Counter())[cls] += 1
        if a.verbose or cls != "clean":
            print(f"{cls:9s} {c.family:14s} {c.name[:50]:50s} {last}")
    print(f"\n{len(results)} cases in {time.time() - t0:.0f} s, code at {a.root}\n")
    print("| family | cases | " + " | ".join(CLASSES) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in CLASSES) + " |")
    total: Counter[str] = Counter()
    for fam, cnt in table.items():
        total += cnt
        print(f"| {fam} | {sum(cnt.values())} | " + " | ".join(str(cnt[k]) for k in CLASSES) + " |")
    print(f"| all | {sum(total.values())} | " + " | ".join(str(total[k]) for k in CLASSES) + " |")


if __name__ == "__main__":
    main()
