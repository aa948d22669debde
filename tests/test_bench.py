"""Smoke test of the benchmark harness: it runs and emits the documented JSON fields."""
from __future__ import annotations

import json

from jaxtrip.cli import main

FIELDS = {"batch", "n_cells", "dtype", "dt_s", "sim_seconds", "compile_s", "wall_s",
          "sim_seconds_per_wall_second", "device", "jax_version"}


def test_bench_emits_json_rows(capsys):
    assert main(["bench", "--batch", "8", "--sim-seconds", "2", "--json", "--repeat", "1"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    rows = [json.loads(ln) for ln in lines]
    assert len(rows) == 1
    row = rows[0]
    assert FIELDS <= set(row)
    assert row["batch"] == 8 and row["dtype"] == "float32" and row["n_cells"] == 32
    assert row["sim_seconds"] == 12.0                     # 2 s recorded + 10 s plant pre-roll
    assert row["wall_s"] > 0 and row["sim_seconds_per_wall_second"] > 0
    assert abs(row["sim_seconds_per_wall_second"] - 8 * 12.0 / row["wall_s"]) < 0.01 * row["sim_seconds_per_wall_second"] + 0.1
