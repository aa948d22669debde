"""``--resume`` remembers the command-line flags (``jaxtrip sweep`` and ``jaxtrip operability``):
``--chunk-size``, ``--lanes`` and the ``--set`` overrides are stored in the run folder's
``chunks/fingerprint.json``; a resume without them reuses them, one with other values is
refused in one line naming what changed; ``--dry-run --resume`` reports the chunks done. And
the output folders of ``tune`` / ``operability`` (``results/<config name>/``), ``tune`` without
a ``[tune]`` table.

One compiled program (8 cells, a 10 m stand, 2 lanes) serves every sweep run here; the
operability and tune tests replace the compute by fakes (their plumbing is what is tested).
"""
from __future__ import annotations

import importlib
import json
import os
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jaxtrip import cli
from jaxtrip import io as jio
from jaxtrip.config import ConfigError
from engine_configs import config_from_dict, load_config
S = importlib.import_module("jaxtrip.engines.sweep")   # the module (jaxtrip.engines.sweep is also the API's function)

TINY = """\
n_cells = 8
duration = 10.0
v_peak = 1.0
a_peak = 1.0
trip.stand_length = 10.0

[run]
seed = 5

[sweep]
mode = ["active", "constant"]
Hs = [0.0, 6.0]
duration_margin = 2.0
"""


@pytest.fixture(autouse=True)
def _keep_xla_flags(monkeypatch):
    """cli.main may split the CPU into host devices through XLA_FLAGS; keep that from leaking."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.setattr(cli, "use_host_cores", lambda n=None: 0)


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.strip()


def stored_flags(out: Path) -> dict:
    return json.loads((out / "chunks" / "fingerprint.json").read_text())["flags"]


# ----------------------------------------------------------------------------------------------
# the rules (no compute)

def test_resume_flags_reuse_and_refuse():
    doc = {"chunk_size": 256, "lanes": 8, "flags": {"chunk_size": None, "lanes": 8, "set": ["sweep.seeds=3"]}}
    flags, notes = S.resume_flags([doc], {"chunk_size": None, "lanes": None, "set": []}, where="o")
    assert flags == {"chunk_size": None, "lanes": 8, "set": ["sweep.seeds=3"]}
    assert notes == ["--lanes 8", "--set sweep.seeds=3"]
    # the same values given again, or the value the config gave: not a change
    assert S.resume_flags([doc], {"chunk_size": 256, "lanes": 8, "set": ["sweep.seeds=3"]}, where="o")[1] == []
    with pytest.raises(ConfigError) as ei:
        S.resume_flags([doc], {"chunk_size": 64, "lanes": None, "set": []}, where="o")
    assert str(ei.value) == ("cannot --resume the sweep in o/: --chunk-size 64 (the interrupted run used 256); give "
                             "the interrupted run's flags (or none: --resume reuses them), or rerun without --resume "
                             "to start over")
    with pytest.raises(ConfigError, match=r"--lanes 16 \(the interrupted run used 8\); --set sweep.seeds=4 \(the "
                                          r"interrupted run used --set sweep.seeds=3\)"):
        S.resume_flags([doc], {"chunk_size": None, "lanes": 16, "set": ["sweep.seeds=4"]}, where="o")
    # another spelling of the same config is not a change
    same = S.resume_flags([doc], {"set": ["seeds=3"]}, where="o", same_config=lambda a, b: True)[0]
    assert same["set"] == ["seeds=3"]
    # a run stored by an older version, or by a library call (overrides unknown): nothing to reuse or refuse
    assert S.resume_flags([{"fingerprint": "x"}], {"set": ["a=1"]}, where="o")[0]["set"] == ["a=1"]
    assert S.resume_flags([None], {"chunk_size": 3}, where="o") == ({"chunk_size": 3, "lanes": None, "set": []}, [])


def test_dry_run_resume_reports_the_chunks_done(tmp_path, capsys):
    p = write(tmp_path / "tiny.toml", TINY + "lanes = 2\n")
    out = tmp_path / "o"
    plan = S.plan_sweep(load_config(p, ["sweep.seeds=2"]), chunk_size=3)          # 8 scenarios: 3 + 3 + 2
    names = S._output_names(plan.chi_gammas)
    for k in (0, 2):
        rows = plan.chunks[k][1]
        S._write_chunk(out / "chunks" / f"chunk_{k:05d}.npz", k, rows, np.ones((len(rows), len(names))), names,
                       plan.fingerprint)
    jio.atomic_write_json(out / "chunks" / "fingerprint.json", {
        "fingerprint": plan.fingerprint, "n_scenarios": 8, "n_chunks": 3, "chunk_size": 3, "lanes": 2,
        "flags": {"chunk_size": 3, "lanes": None, "set": ["sweep.seeds=2"]}})
    assert cli.main(["sweep", str(p), "--out", str(out), "--dry-run", "--resume"]) == 0
    cap = capsys.readouterr()
    assert "--resume with the interrupted run's --chunk-size 3 --set sweep.seeds=2" in cap.err
    assert "8 scenarios (4 cells x 2 seeds) in 3 chunk(s) of <= 3" in cap.out
    assert "resume: 2 of 3 chunks done (5 of 8 scenarios), 1 to compute" in cap.out
    # changed flags: the refusal a real resume gives, before anything else
    assert cli.main(["sweep", str(p), "--out", str(out), "--dry-run", "--resume", "--chunk-size", "4"]) == 2
    assert one_line(capsys) == (f"error: cannot --resume the sweep in {out}/: --chunk-size 4 (the interrupted run "
                                "used 3); give the interrupted run's flags (or none: --resume reuses them), or "
                                "rerun without --resume to start over")
    assert cli.main(["sweep", str(p), "--out", str(out), "--dry-run", "--resume", "--set", "sweep.Hs=[0.0, 8.0]"]) == 2
    assert one_line(capsys).startswith(f"error: cannot --resume the sweep in {out}/: --set sweep.Hs=[0.0, 8.0] (the "
                                       "interrupted run used --set sweep.seeds=2)")
    # the same config spelled otherwise is accepted; a config changed since is refused by its fingerprint
    assert cli.main(["sweep", str(p), "--out", str(out), "--dry-run", "--resume", "--set", "seeds=2"]) == 0
    assert "resume: 2 of 3 chunks done" in capsys.readouterr().out
    write(p, TINY + "lanes = 2\nTp = [9.0]\n")
    assert cli.main(["sweep", str(p), "--out", str(out), "--dry-run", "--resume"]) == 2
    err = capsys.readouterr().err.splitlines()       # the note on the reused flags, then the error
    assert len(err) == 2 and err[1].startswith(f"error: cannot --resume the sweep in {out}/: its config changed")


# ----------------------------------------------------------------------------------------------
# real runs (one compiled program)

def test_sweep_resume_reuses_the_flags(tmp_path, capsys):
    p = write(tmp_path / "tiny.toml", TINY)
    out = tmp_path / "o"
    flags = ["--chunk-size", "1", "--lanes", "2", "--set", "sweep.seeds=2"]
    assert cli.main(["sweep", str(p), "--out", str(out), *flags, "--max-chunks", "3", "-q"]) == 0   # "interrupted"
    chunks = sorted((out / "chunks").glob("chunk_*.npz"))
    assert len(chunks) == 3 and not (out / "summary.csv").exists()
    assert stored_flags(out) == {"chunk_size": 1, "lanes": 2, "set": ["sweep.seeds=2"]}
    before = [c.stat().st_mtime_ns for c in chunks]
    # a rerun without --resume or --force is refused before any compute: the chunks are kept
    assert cli.main(["sweep", str(p), "--out", str(out), *flags]) == 2
    assert one_line(capsys) == (f"error: '--out' = \"{out}\": already holds an interrupted run's 3 saved chunks; "
                                "add --resume to finish it, or --force to discard it and start over")
    # other flags are refused, one line naming them; nothing is touched
    for extra, what in ((["--chunk-size", "4"], "--chunk-size 4 (the interrupted run used 1)"),
                        (["--lanes", "4"], "--lanes 4 (the interrupted run used 2)"),
                        (["--set", "sweep.seeds=3"], "--set sweep.seeds=3 (the interrupted run used --set sweep.seeds=2)")):
        assert cli.main(["sweep", str(p), "--out", str(out), "--resume", *extra]) == 2
        assert one_line(capsys).startswith(f"error: cannot --resume the sweep in {out}/: {what}; ")
    assert [c.stat().st_mtime_ns for c in chunks] == before
    # a bare --resume finishes with the stored flags, keeping the finished chunks
    assert cli.main(["sweep", str(p), "--out", str(out), "--resume", "--no-progress"]) == 0
    cap = capsys.readouterr()
    assert "sweep: --resume with the interrupted run's --chunk-size 1 --lanes 2 --set sweep.seeds=2" in cap.err
    assert f"8 scenarios -> {out}/summary.csv" in cap.out
    assert [c.stat().st_mtime_ns for c in chunks] == before
    man = json.loads((out / "manifest.json").read_text())
    assert (man["n_scenarios"], man["chunk_size"], man["lanes"], man["scenarios_computed_here"]) == (8, 1, 2, 5)
    assert stored_flags(out) == {"chunk_size": 1, "lanes": 2, "set": ["sweep.seeds=2"]}
    # the same numbers as one uninterrupted run
    whole = S.run_sweep(load_config(p, ["sweep.seeds=2"]), tmp_path / "whole", chunk_size=1, lanes=2, progress=False)
    pd.testing.assert_frame_equal(pd.read_csv(out / "summary.csv"), pd.read_csv(tmp_path / "whole" / "summary.csv"))
    assert len(whole) == 8
    # run_sweep itself: a resume without chunk_size / lanes keeps those the interrupted call was given
    cfg = load_config(p, ["sweep.seeds=2"])
    assert S.run_sweep(cfg, tmp_path / "lib", chunk_size=3, lanes=2, progress=False, max_chunks=1) is None
    assert stored_flags(tmp_path / "lib") == {"chunk_size": 3, "lanes": 2, "set": None}
    df = S.run_sweep(cfg, tmp_path / "lib", resume=True, progress=False)
    assert len(df) == 8 and json.loads((tmp_path / "lib" / "manifest.json").read_text())["chunk_size"] == 3
    with pytest.raises(ConfigError, match=r"--chunk-size 2 \(the interrupted run used 3\)"):
        S.run_sweep(cfg, tmp_path / "lib", resume=True, chunk_size=2, lanes=2, progress=False)


# ----------------------------------------------------------------------------------------------
# operability: the --set overrides (no compute: run_sweep is replaced by a fake that stops)

OPER = """\
n_cells = 16
a_peak = 1.0
v_peak = 0.5
duration = 24.0
"trip.stand_length" = 3.0
"trip.n_stands" = 2
"trip.t_connection" = 2.0
[run]
seed = 0
[operability]
modes = ["active", "constant"]
Hs = [2.0, 4.0]
Tp = [10.0]
speeds = [0.25, 0.5]
seeds = 10
dp_below_bar = 10.0
dp_above_bar = 15.0
scatter = "{scatter}"
"""
SCATTER = "Hs_m,Tp_s,occurrences\n1.5,9.0,50\n3.0,8.5,50\n"


@pytest.fixture
def fake_sweeps(monkeypatch):
    """Replace run_sweep: record the call, store the flags as the real one does, stop (None)."""
    calls = []

    def fake(cfg, out, resume=False, progress=True, *, plan=None, flags=None, **kw):
        calls.append({"cfg": cfg, "out": Path(out), "resume": resume, "plan": plan, "flags": flags})
        jio.atomic_write_json(Path(out) / "chunks" / "fingerprint.json", {
            "fingerprint": "x", "chunk_size": plan.chunk_size, "lanes": plan.lanes, "flags": flags})
        return None

    monkeypatch.setattr(S, "run_sweep", fake)
    return calls


def test_operability_resume_reuses_the_overrides(tmp_path, capsys, fake_sweeps):
    p = write(tmp_path / "op.toml", OPER.format(scatter=write(tmp_path / "sc.csv", SCATTER)))
    out = tmp_path / "o"
    assert cli.main(["operability", str(p), "--out", str(out), "--set", "operability.seeds=20", "-q"]) == 0
    assert [c["out"] for c in fake_sweeps] == [out / "runs" / "v_0.25", out / "runs" / "v_0.5"]
    assert fake_sweeps[0]["flags"]["set"] == ["operability.seeds=20"] and fake_sweeps[0]["plan"].n_seeds == 20
    fake_sweeps.clear()
    assert cli.main(["operability", str(p), "--out", str(out), "--resume"]) == 0
    assert "operability: --resume with the interrupted run's --set operability.seeds=20" in capsys.readouterr().err
    assert all(c["resume"] and c["plan"].n_seeds == 20 and c["flags"]["set"] == ["operability.seeds=20"]
               for c in fake_sweeps) and len(fake_sweeps) == 2
    fake_sweeps.clear()
    assert cli.main(["operability", str(p), "--out", str(out), "--resume", "--set", "operability.seeds=30"]) == 2
    assert one_line(capsys) == (f"error: cannot --resume the operability run in {out}/: --set operability.seeds=30 "
                                "(the interrupted run used --set operability.seeds=20); give the interrupted run's "
                                "flags (or none: --resume reuses them), or rerun without --resume to start over")
    assert not fake_sweeps


# ----------------------------------------------------------------------------------------------
# output folders: results/<config name>/; tune needs its [tune] table

def test_operability_default_out_is_the_config_name(tmp_path, monkeypatch, fake_sweeps):
    p = write(tmp_path / "cfgs" / "north_sea.toml", OPER.format(scatter=write(tmp_path / "sc.csv", SCATTER)))
    monkeypatch.chdir(tmp_path)
    assert cli.main(["operability", str(p), "-q"]) == 0
    assert fake_sweeps[0]["out"] == Path("results") / "north_sea" / "runs" / "v_0.25"


def test_tune_default_out_is_the_config_name_and_needs_a_tune_table(tmp_path, monkeypatch, capsys):
    from jaxtrip.engines import tuning as T

    seen = []
    real_run_tuning = T.run_tuning

    def fake_run_tuning(cfg, out_dir=None, **kw):
        seen.append(Path(out_dir))
        return {"tuned": None, "schedule": [], "heldout_dp_default_bar": 1.0, "heldout_dp_tuned_bar": None,
                "heldout_dp_scheduled_bar": None}

    monkeypatch.setattr(T, "run_tuning", fake_run_tuning)
    monkeypatch.chdir(tmp_path)
    bare = write(tmp_path / "calm.toml", 'mode = "active"\n')
    assert cli.main(["tune", str(bare)]) == 2
    assert one_line(capsys) == ("error: 'tune' = None: a tuning config needs a [tune] table (params, Hs, Tp, seeds, "
                                "steps, ...): see `jaxtrip tune --help` and sweeps/tune.toml")
    assert not seen and not (tmp_path / "results").exists()
    for name in ("rough", "calm_sea"):
        p = write(tmp_path / "cfgs" / f"{name}.toml", 'mode = "active"\n[tune]\nsteps = 1\n')
        assert cli.main(["tune", str(p), "-q"]) == 0
    assert seen == [Path("results") / "rough", Path("results") / "calm_sea"]
    assert cli.main(["tune", str(p), "--out", str(tmp_path / "elsewhere"), "-q"]) == 0
    assert seen[-1] == tmp_path / "elsewhere"
    # run_tuning itself defaults to the same folder (its body replaced: the folder is what is tested)
    stages = []
    from jaxtrip.engines.tuning import run as tuning_run
    monkeypatch.setattr(tuning_run, "_run_tuning", lambda cfg, stage, **kw: stages.append(stage) or {})
    real_run_tuning(config_from_dict(tomllib.loads('mode = "active"\n[tune]\nsteps = 1\n'), name="windy"))
    assert len(stages) == 1 and (tmp_path / "results" / "windy").is_dir()
