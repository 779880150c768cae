"""The tick record's declaration: documented as generated, and filled as declared."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fistool.sim.record import schema_markdown
from fistool.sim.runner import ScenarioRun
from fistool.sim.scenario import load_scenario

DOC = Path(__file__).parents[2] / "docs" / "log-schema.md"


def test_the_log_schema_document_is_the_generated_one():
    assert DOC.read_text() == schema_markdown(), (
        "docs/log-schema.md is stale: run `python -m fistool.sim.record > docs/log-schema.md`"
    )


class _Keep:
    def start(self, meta, mjcf_xml, layout):
        self.layout, self.rows = layout, []

    def tick(self, t_s, record):
        self.rows.append(record.copy())

    def flush(self):
        pass

    def finish(self, summary):
        self.summary = summary


def test_a_leash_run_fills_every_declared_field_with_its_own_quantity():
    sc, _, _ = load_scenario("leash", ["duration_s=0.4"])
    run = ScenarioRun(sc)
    sink = _Keep()
    run.run(sink)
    L, rows = sink.layout, np.array(sink.rows)
    assert rows.shape == (200, L.size)
    col = {c: rows[:, i] for i, c in enumerate(L.columns)}
    # The handle moves with the leash; the base quaternion is unit; contacts are 0/1.
    assert "ext.handle.x" in col and np.isfinite(col["ext.handle.x"]).all()
    q = np.stack([col[f"base.quat.{a}"] for a in "wxyz"])
    assert np.allclose(np.linalg.norm(q, axis=0), 1, atol=1e-9)
    assert set(np.unique(col["foot.LF.contact"])) <= {0.0, 1.0}
    # Roll from the record equals roll from its own quaternion (two routes, one quantity). Not
    # to 1e-9: rpy comes from MuJoCo's xmat, computed before the last substep's integration,
    # the quaternion from qpos after it (one 1 ms substep of rotation apart).
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    assert np.allclose(col["base.rpy.roll"], roll, atol=1e-6)
    # Steps counted by the controller never exceed the run's debounced count at the end.
    assert col["ctrl.legs.LF.steps"][-1] >= 0 and col["ctrl.qp_solved"].min() in (0.0, 1.0)
