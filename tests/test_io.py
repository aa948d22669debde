"""Atomic writes, trace CSVs, manifest and figures."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from jaxtrip import io as jio
from jaxtrip.report.plotting import plot_panels


def _no_temp_files(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")] == []


def test_atomic_writes(tmp_path):
    p = jio.atomic_write_text(tmp_path / "sub" / "a.txt", "hello\n")
    assert p.read_text() == "hello\n"
    jio.atomic_write_text(p, "replaced")
    assert p.read_text() == "replaced"
    b = jio.atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert b.read_bytes() == b"\x00\x01"
    j = jio.atomic_write_json(tmp_path / "c.json", {"x": np.float32(1.5), "a": np.arange(3), "p": tmp_path})
    assert json.loads(j.read_text()) == {"x": 1.5, "a": [0, 1, 2], "p": str(tmp_path)}
    c = jio.atomic_write_csv(tmp_path / "d.csv", ["a", "b"], [[1, "x"], [2, "y"]])
    assert c.read_text() == "a,b\n1,x\n2,y\n"
    assert _no_temp_files(tmp_path) and _no_temp_files(tmp_path / "sub")
    umask = os.umask(0)
    os.umask(umask)
    assert os.stat(p).st_mode & 0o777 == 0o666 & ~umask  # as open() would make it, not mkstemp's 0600


def test_atomic_write_failure_keeps_old_file(tmp_path):
    p = jio.atomic_write_text(tmp_path / "a.txt", "old")
    with pytest.raises(RuntimeError):
        with jio.atomic_open(p) as f:
            f.write("partial")
            raise RuntimeError("boom")
    assert p.read_text() == "old"
    assert _no_temp_files(tmp_path)


def test_trace_csv_round_trip(tmp_path):
    t = np.arange(2001) * 0.005
    cols = {"power_kW": np.sin(t) * 1234.5678, "t_s": t, "p_bh_bar": 180.0 + 1e-3 * np.cos(t),
            "layer": (t > 5).astype(int)}
    p = jio.write_trace_csv(tmp_path / "trace.csv", cols)
    lines = p.read_text().splitlines()
    assert lines[0] == "t_s,power_kW,p_bh_bar,layer"  # t_s first, then in order
    assert lines[1].startswith("0,0,180.001,0")
    back = jio.read_trace_csv(p)
    assert list(back) == ["t_s", "power_kW", "p_bh_bar", "layer"]
    for k, v in cols.items():
        np.testing.assert_allclose(back[k], v, rtol=1e-6, atol=1e-9)
    assert _no_temp_files(tmp_path)


def test_trace_csv_accepts_jax_and_nonfinite(tmp_path):
    import jax.numpy as jnp

    """No inf or NaN is written as a number: a non-finite value is an empty field (read back as
    NaN), a float column with no finite value is left out; integer columns are kept."""
    p = jio.write_trace_csv(tmp_path / "t.csv", {"t_s": jnp.arange(3.0), "x_m": jnp.array([jnp.nan, jnp.inf, 1.0]),
                                                 "off_bar": jnp.full(3, jnp.nan), "n": np.arange(3)})
    text = p.read_text()
    assert text.splitlines() == ["t_s,x_m,n", "0,,0", "1,,1", "2,1,2"]
    assert "nan" not in text.lower() and "inf" not in text.lower()
    back = jio.read_trace_csv(p)
    assert list(back) == ["t_s", "x_m", "n"]
    assert np.isnan(back["x_m"][:2]).all() and back["x_m"][2] == 1.0


def test_trace_csv_errors(tmp_path):
    with pytest.raises(ValueError, match="'t_s'"):
        jio.write_trace_csv(tmp_path / "x.csv", {"t": np.arange(3)})
    with pytest.raises(ValueError, match="has 2 rows"):
        jio.write_trace_csv(tmp_path / "x.csv", {"t_s": np.arange(3.0), "a": np.arange(2.0)})
    with pytest.raises(ValueError, match="1-D"):
        jio.write_trace_csv(tmp_path / "x.csv", {"t_s": np.zeros((2, 2))})


def test_manifest(tmp_path):
    m = jio.manifest({"run": "x", "value": np.float64(2.0)})
    for key in ("jaxtrip_version", "git_commit", "jax_version", "devices", "default_dtype", "python_version",
                "timestamp"):
        assert key in m, key
    assert m["run"] == "x" and m["value"] == 2.0
    assert isinstance(m["git_commit"], str) and m["git_commit"] and m["git_dirty"] in (True, False, None)
    json.dumps(m)
    assert jio.git_info(tmp_path) == ("unknown", None)  # not a git checkout: no failure


def test_provenance_falls_back_only_on_what_can_happen(tmp_path, monkeypatch):
    """No git on the machine (OSError), or no such folder: the commit is "unknown"; the
    version comes from the leaf module the package face re-exports."""
    import jaxtrip
    from jaxtrip._version import __version__

    monkeypatch.setenv("PATH", str(tmp_path))          # no git executable to be found
    assert jio.git_info() == ("unknown", None)
    assert jio.git_info(tmp_path / "missing") == ("unknown", None)
    assert jio.manifest()["jaxtrip_version"] == __version__ == jaxtrip.__version__
    assert jio.peak_rss_mb() > 0


def test_format_value_never_fails():
    """A value with no TOML spelling is shown as its repr; other errors are not swallowed."""
    from jaxtrip.config.errors import format_value

    class Thing:
        def __repr__(self):
            return "<thing>"

    looped: list = [1]
    looped.append(looped)
    assert format_value(None) == "None"
    assert format_value(Thing()) == "<thing>"
    assert format_value([1, None]) == "[1, None]"
    assert format_value(looped) == "[1, [...]]"
    assert format_value(np.float64(2.5)) == "2.5"


def test_plot_panels(tmp_path):
    t = np.linspace(0.0, 10.0, 501)
    panels = [
        {"title": "heave", "ylabel": "z [m]", "series": [("rig", np.sin(t), {"color": "C0"}), ("bit", 0.1 * np.cos(t))]},
        {"ylabel": "power [kW]", "series": [("P", t ** 2, {"linestyle": "--"}),
                                            ("sampled", np.ones(11), {"t": np.linspace(0, 10, 11), "marker": "o"})],
         "hlines": [(50.0, "P_max")]},
    ]
    p = plot_panels(tmp_path / "figs" / "trace.png", t, panels, title="test run")
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert _no_temp_files(tmp_path / "figs")
    with pytest.raises(ValueError, match="samples"):
        plot_panels(tmp_path / "bad.png", t, [{"series": [("y", np.ones(3))]}])


def test_interrupted_run_counts_what_a_rerun_would_discard(tmp_path):
    """A sweep's saved chunks, or an operability / plan run's finished speeds and saved chunks
    in runs/, are an interrupted run; a finished result (manifest.json) or stray files are not."""
    assert jio.interrupted_run(tmp_path / "absent") is None
    (tmp_path / "s" / "chunks").mkdir(parents=True)
    (tmp_path / "s" / "chunks" / "fingerprint.json").write_text("{}")
    assert jio.interrupted_run(tmp_path / "s") is None                    # nothing computed yet
    (tmp_path / "s" / "chunks" / "chunk_00000.npz").write_bytes(b"x")
    (tmp_path / "s" / "chunks" / ".chunk_00001.npz.abc.tmp").write_bytes(b"half")
    assert jio.interrupted_run(tmp_path / "s") == "an interrupted run's 1 saved chunk"
    for tag in ("v_0.2", "v_0.4"):
        (tmp_path / "p" / "runs" / tag / "chunks").mkdir(parents=True)
    (tmp_path / "p" / "runs" / "v_0.2" / "manifest.json").write_text("{}")
    for k in range(2):
        (tmp_path / "p" / "runs" / "v_0.4" / "chunks" / f"chunk_{k:05d}.npz").write_bytes(b"x")
    assert jio.interrupted_run(tmp_path / "p") == "an interrupted run's 1 finished sweep and 2 saved chunks"
    (tmp_path / "p" / "manifest.json").write_text("{}")
    assert jio.interrupted_run(tmp_path / "p") is None                    # finished: finished_result's case
