"""Weather persistence (:mod:`jaxtrip.engines.operability.weather`) and CSVs without inf / NaN.

Every expected value is an independent fact: hand-counted waits of periodic series, the
geometric wait of independent steps, the expected waiting time for a run of successes,
Sheppard's orthant probability and the bivariate normal CDF (scipy) for the lag-1 correlation
of a translated AR(1), chi-square goodness of fit for the marginal. No rig is simulated.
"""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from engine_configs import config_from_dict
from jaxtrip.config import ConfigError
from jaxtrip.engines import operability as O
from jaxtrip.engines.operability import weather as W
from jaxtrip.engines.operability.downtime import finite_csv
from jaxtrip.engines.operability.run import _flagged_envelope, _mapped_frame


def _scatter():
    return O.load_scatter(O.DEFAULT_SCATTER).bins


def _two_level(p_low=0.5):
    return pd.DataFrame({"Hs_m": [1.0, 5.0], "Tp_s": [8.0, 12.0], "probability": [p_low, 1.0 - p_low]})


# ------------------------------------------------------------------------------ read_hindcast
def test_read_hindcast_hours_and_iso(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("# a comment\ntime,Hs_m,Tp_s\n2020-01-01T00:00,1.5,8\n2020-01-01T03:00,2.0,9\n"
                 "2020-01-01T06:00,0.0,10\n")
    s = W.read_hindcast(p)
    assert list(s["time_h"]) == [0.0, 3.0, 6.0] and list(s["Hs_m"]) == [1.5, 2.0, 0.0]
    q = tmp_path / "hours.csv"
    q.write_text("time_h,Hs,Tp\n10,1,8\n11,1,8\n12,2,9\n")
    s = W.read_hindcast(q)
    assert list(s["time_h"]) == [0.0, 1.0, 2.0] and W.series_dt_h(s) == 1.0


@pytest.mark.parametrize("body, words", [
    ("time_h,Hs_m,Tp_s\n0,1,8\n3,1,8\n9,1,8\n", ["time_h", "line 4", "gaps"]),
    ("time_h,Hs_m,Tp_s\n0,1,8\n3,1,8\n3,1,8\n", ["time_h", "line 4", "increase strictly"]),
    ("time_h,Hs_m,Tp_s\n0,1,8\n3,-0.5,8\n6,1,8\n", ["Hs_m", "-0.5", "line 3", ">= 0"]),
    ("time_h,Hs_m,Tp_s\n0,1,8\n3,1,0\n6,1,8\n", ["Tp_s", "line 3", "> 0"]),
    ("time_h,Hs_m,Tp_s\n0,1,8\n3,nan,8\n6,1,8\n", ["Hs_m", "nan", "line 3", "finite"]),
    ("time_h,Hs_m,Tp_s\n0,1,8\n3,1,inf\n6,1,8\n", ["Tp_s", "inf", "line 3", "finite"]),
    ("time,Hs_m,Tp_s\n2020-01-01T00:00,1,8\nyesterday,1,8\n", ["time", "yesterday", "line 3"]),
    ("time_h,Hs_m\n0,1\n3,1\n", ["column Tp", "tp_s"]),
    ("time_h,Hs_m,Tp_s\n0,1,8\n", ["at least two rows"]),
])
def test_read_hindcast_errors_are_one_line(tmp_path, body, words):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(ValueError) as e:
        W.read_hindcast(p)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg
    for w in words:
        assert w in msg, (w, msg)


# ------------------------------------------------------------------------- synthetic_hindcast
def test_synthetic_marginal_chisquare_independent_steps():
    """persistence_h = 0: independent draws of the scatter's bins; chi-square goodness of fit of
    the joint (Hs, Tp) counts (bins expecting < 5 pooled)."""
    bins = _scatter()
    s = W.synthetic_hindcast(bins, 3.0 * 40000, seed=7, dt_h=3.0, persistence_h=0.0)
    n = len(s)
    assert n == 40000
    key = list(zip(bins["Hs_m"], np.round(bins["Tp_s"], 9)))
    got = pd.Series(list(zip(s["Hs_m"], np.round(s["Tp_s"], 9)))).value_counts()
    assert set(got.index) <= set(key)
    obs = np.array([got.get(k, 0) for k in key], float)
    exp = bins["probability"].to_numpy() * n
    small = exp < 5
    obs = np.append(obs[~small], obs[small].sum())
    exp = np.append(exp[~small], exp[small].sum())
    assert stats.chisquare(obs, exp * obs.sum() / exp.sum()).pvalue > 1e-3


def test_synthetic_marginal_with_persistence():
    """A persistent series keeps the scatter's Hs marginal (50 years at 3 h, tau = 18 h)."""
    bins = _scatter()
    s = W.synthetic_hindcast(bins, 50 * 8766.0, seed=3, dt_h=3.0, persistence_h=18.0)
    p = bins.groupby("Hs_m")["probability"].sum()
    f = s["Hs_m"].value_counts(normalize=True).reindex(p.index, fill_value=0.0)
    assert np.abs(f.to_numpy() - p.to_numpy()).max() < 0.015
    # the conditional Tp of the most common row (Hs 1.5 m) against the scatter's row
    row = bins[bins["Hs_m"] == 1.5]
    q = (row["probability"] / row["probability"].sum()).to_numpy()
    g = s.loc[s["Hs_m"] == 1.5, "Tp_s"].round(9).value_counts(normalize=True)
    g = g.reindex(row["Tp_s"].round(9), fill_value=0.0).to_numpy()
    assert np.abs(g - q).max() < 0.02


@pytest.mark.parametrize("tau, dt", [(18.0, 3.0), (6.0, 3.0), (24.0, 1.0)])
def test_lag1_two_levels_sheppard(tau, dt):
    """Two equally likely Hs levels: the latent threshold is 0, and for a standard bivariate
    normal of correlation phi P(Z1 > 0, Z2 > 0) = 1/4 + arcsin(phi) / (2 pi) (Sheppard), so the
    lag-1 correlation of the two-level series is 2 arcsin(phi) / pi, phi = exp(-dt / tau)."""
    s = W.synthetic_hindcast(_two_level(), 200000 * dt, seed=11, dt_h=dt, persistence_h=tau)
    x = (s["Hs_m"].to_numpy() > 3).astype(float)
    r = np.corrcoef(x[:-1], x[1:])[0, 1]
    assert r == pytest.approx(2 * math.asin(math.exp(-dt / tau)) / math.pi, abs=0.01)
    assert x.mean() == pytest.approx(0.5, abs=0.02)


def test_lag1_shipped_scatter_bivariate_normal():
    """The lag-1 correlation of Hs from the North Atlantic scatter at tau = 18 h, dt = 3 h
    against E[Hs_t Hs_t+1] from the rectangle probabilities of the bivariate normal of
    correlation exp(-3/18) between the marginal's normal quantiles (scipy)."""
    bins = _scatter()
    p = bins.groupby("Hs_m")["probability"].sum()
    h, pk = p.index.to_numpy(float), p.to_numpy(float)
    phi = math.exp(-3.0 / 18.0)
    c = np.concatenate([[-9.0], stats.norm.ppf(np.clip(np.cumsum(pk)[:-1], 1e-15, 1 - 1e-15)), [9.0]])
    mvn = stats.multivariate_normal([0.0, 0.0], [[1.0, phi], [phi, 1.0]])
    F = np.array([[mvn.cdf([a, b]) for b in c] for a in c])
    P = F[1:, 1:] - F[:-1, 1:] - F[1:, :-1] + F[:-1, :-1]
    mu, var = (pk * h).sum(), (pk * h * h).sum() - (pk * h).sum() ** 2
    rho = ((P * np.outer(h, h)).sum() - mu * mu) / var
    s = W.synthetic_hindcast(bins, 60 * 8766.0, seed=5, dt_h=3.0, persistence_h=18.0)
    x = s["Hs_m"].to_numpy()
    assert np.corrcoef(x[:-1], x[1:])[0, 1] == pytest.approx(rho, abs=0.015)
    assert rho < phi                       # the translation lowers the correlation a little


def test_synthetic_is_seeded_and_checks_arguments():
    bins = _two_level()
    a = W.synthetic_hindcast(bins, 300.0, seed=1)
    pd.testing.assert_frame_equal(a, W.synthetic_hindcast(bins, 300.0, seed=1))
    assert not a.equals(W.synthetic_hindcast(bins, 300.0, seed=2))
    for kw in ({"hours": -1.0}, {"dt_h": 0.0}, {"persistence_h": -1.0}, {"hours": 2.0}):
        with pytest.raises(ValueError):
            W.synthetic_hindcast(bins, **{"hours": 300.0, "seed": 0, **kw})


def test_shipped_hindcast_regenerates():
    assert W.SHIPPED_HINDCAST.read_text(encoding="utf-8") == W.shipped_hindcast_text()
    s = W.read_hindcast(W.SHIPPED_HINDCAST)
    assert len(s) == 14610 and W.series_dt_h(s) == 3.0


# -------------------------------------------------------------------------- waiting_on_weather
def test_wait_periodic_by_hand():
    """Period 1111 00 (a = 4 operable, b = 2 not), window of L = 2 steps (5 h at 3 h steps):
    within a period the starts wait 0, 0, 0, 1 + 2, 2, 1 steps = 6 steps. Over 10 periods the
    last period's 3 starts with a wait find no window (never within the series), so the mean
    over the 57 that find one is 9 x 6 / 57 steps."""
    op = np.tile([1, 1, 1, 1, 0, 0], 10).astype(bool)
    w = W.waiting_on_weather(op, 5.0, 3.0)
    assert w["window_steps"] == 2 and w["n_starts"] == 60
    assert w["mean_wait_h"] == pytest.approx(3.0 * 54 / 57)
    assert w["never_within_series_frac"] == pytest.approx(3 / 60)
    assert w["frac_operable"] == pytest.approx(4 / 6)
    # 11111 000 with L = 3: waits 0, 0, 0, 2 + 3, 1 + 3, 3, 2, 1 = 15 steps per period of 8
    op = np.tile([1, 1, 1, 1, 1, 0, 0, 0], 50).astype(bool)
    w = W.waiting_on_weather(op, 3.0, 1.0)
    assert w["mean_wait_h"] == pytest.approx(49 * 15 / (400 - 2 - 3))
    # a window exactly as long as the operable spell, and one longer than any
    assert W.waiting_on_weather(np.array([1, 0, 1, 1], bool), 2.0, 1.0)["mean_wait_h"] == pytest.approx(1.0)
    none = W.waiting_on_weather(np.array([1, 0, 1, 1], bool), 3.0, 1.0)
    assert math.isnan(none["mean_wait_h"]) and none["never_within_series_frac"] == 1.0


def test_wait_memoryless_limit_and_runs():
    """Independent steps operable with probability f: the wait for one step is geometric, mean
    dt (1/f - 1); for L steps in a row the expected number of trials to the end of the first run
    is (1 - f^L) / ((1 - f) f^L), so the run starts after that minus L steps."""
    rng = np.random.default_rng(42)
    for f in (0.3, 0.8):
        op = rng.random(400000) < f
        w = W.waiting_on_weather(op, 2.0, 3.0)
        assert w["mean_wait_h"] == pytest.approx(3.0 * (1 / f - 1), rel=0.03)
    op = rng.random(400000) < 0.5
    w = W.waiting_on_weather(op, 2.0, 1.0)
    assert w["window_steps"] == 2
    assert w["mean_wait_h"] == pytest.approx((1 - 0.25) / (0.5 * 0.25) - 2, rel=0.03)


def test_wait_with_a_series_and_a_function():
    s = pd.DataFrame({"time_h": np.arange(6) * 2.0, "Hs_m": [1, 1, 5, 5, 1, 1.0], "Tp_s": 8.0})
    w = W.waiting_on_weather(lambda x: x["Hs_m"].to_numpy() < 3, 3.0, series=s)
    # dt 2 h, L = 2: starts 0..4 wait 0, 3 (the window at 4), 2, 1, 0 steps; start 5 finds none
    assert w["mean_wait_h"] == pytest.approx(2.0 * (0 + 3 + 2 + 1 + 0) / 5)
    assert w["never_within_series_frac"] == pytest.approx(1 / 6)
    with pytest.raises(ValueError, match="duration_h"):
        W.waiting_on_weather(np.ones(4, bool), 0.0, 1.0)


def test_persistence_waits_longer_than_memoryless():
    """Same marginal (80 % calm), spells of a day against independent steps: the wait for a
    one-step window is the geometric dt (1/f - 1) without persistence and longer with it."""
    bins = _two_level(0.8)
    mapped = bins.assign(v_safe_m_s=[1.0, 0.0])
    iid = W.synthetic_hindcast(bins, 3.0 * 200000, seed=1, persistence_h=0.0)
    per = W.synthetic_hindcast(bins, 3.0 * 200000, seed=1, persistence_h=24.0)
    w0 = W.persistence_downtime(mapped, iid, 1.5)
    w1 = W.persistence_downtime(mapped, per, 1.5)
    assert w0["mean_wait_h"] == pytest.approx(3.0 * (1 / 0.8 - 1), rel=0.05)
    assert w1["frac_operable"] == pytest.approx(0.8, abs=0.02)
    assert w1["mean_wait_h"] > 3 * w0["mean_wait_h"]


# ------------------------------------------------------------------------- mapping onto bins
def test_step_speeds_map_like_map_scatter():
    mapped = pd.DataFrame({"Hs_m": [1.5, 1.5, 1.5, 3.0], "Tp_s": [8.0, 10.0, 12.0, 9.0],
                           "v_safe_m_s": [1.0, 0.5, 0.75, 0.25]})
    s = pd.DataFrame({"time_h": np.arange(7) * 3.0, "Hs_m": [0.2, 1.5, 1.6, 2.9, 3.1, 1.0, 1.0],
                      "Tp_s": [7.0, 9.9, 20.0, 14.0, 9.0, 9.0, 11.0]})
    # 0.2 -> row 1.5, Tp 7 -> 8; 1.5 / 9.9 -> 10; 1.6 -> row 3; 2.9 -> row 3; 3.1 above; Tp 9 ties
    # 8 and 10 -> the lower v 0.5; Tp 11 ties 10 and 12 -> 0.5
    assert list(W.step_speeds(mapped, s)) == [1.0, 0.5, 0.25, 0.25, 0.0, 0.5, 0.5]
    assert list(W.operable_steps(mapped, s)) == [True] * 4 + [False, True, True]


# ------------------------------------------------------------------ downtime table and CSVs
def _env():
    rows = [("active", 2.0, 10.0, 1.0, 2.0), ("active", 4.0, 10.0, 0.0, math.inf),
            ("never", 2.0, 10.0, 0.0, math.inf), ("never", 4.0, 10.0, 0.0, math.inf)]
    return pd.DataFrame(rows, columns=["mode", "Hs", "Tp", "v_safe_m_s", "trip_time_h"])


def test_downtime_table_with_series_and_a_never_operable_mode():
    """Scatter: Hs 1.5 (p 0.6) -> the 2 m cell, Hs 3.5 (p 0.3) -> 4 m, Hs 5 (p 0.1) above the grid.
    active: f = 0.6, T = 2 h, memoryless downtime 2 (1/0.6 - 1) = 4/3 h. The series alternates
    two calm and one rough 3 h step: one-step windows (2 h), so the starts wait 0, 0, 1 step:
    mean 1 h over all but the last start, which finds none if the series ends rough."""
    bins = pd.DataFrame({"Hs_m": [1.5, 3.5, 5.0], "Tp_s": [10.0, 10.0, 10.0], "probability": [0.6, 0.3, 0.1]})
    env = _env()
    mapped = {m: O.map_scatter(env[env["mode"] == m], bins) for m in ("active", "never")}
    s = pd.DataFrame({"time_h": np.arange(30) * 3.0, "Hs_m": np.tile([1.0, 1.2, 3.0], 10), "Tp_s": 10.0})
    d = O.downtime_table(mapped, [1.0], baseline="never", series=s).set_index("mode")
    assert d.loc["active", "downtime_per_trip_h"] == pytest.approx(2.0 * (1 / 0.6 - 1))
    assert d.loc["active", "wow_persistence_h"] == pytest.approx(3.0 * 9 / 29)
    assert d.loc["active", "never_within_series_frac"] == pytest.approx(1 / 30)
    assert d.loc["active", "frac_operable_series"] == pytest.approx(2 / 3)
    assert not d.loc["active", "never_operable"] and bool(d.loc["never", "never_operable"])
    assert "never operable" in d.loc["never", "reason"] and "baseline never" in d.loc["active", "reason"]
    assert d.loc["never", "never_within_series_frac"] == 1.0
    text = finite_csv(d.reset_index())
    assert "inf" not in text.lower() and "nan" not in text.lower()
    back = pd.read_csv(pd.io.common.StringIO(text))
    assert back["never_operable"].tolist() == [False, True] and back["downtime_per_trip_h"].isna().tolist() == [
        False, True]
    # the scatter mapping and the envelope as written by jaxtrip operability
    for frame in (_mapped_frame(mapped), _flagged_envelope(env), mapped["active"]):
        t = finite_csv(frame)
        assert "inf" not in t.lower() and "nan" not in t.lower(), t
    m = mapped["active"]
    assert m["operable"].tolist() == [True, False, False]
    assert "v_safe = 0" in m["not_operable_reason"].iloc[1] and "largest simulated Hs" in m["not_operable_reason"].iloc[2]


def test_downtime_table_without_series_is_unchanged():
    bins = pd.DataFrame({"Hs_m": [1.5, 3.5], "Tp_s": [10.0, 10.0], "probability": [0.5, 0.5]})
    env = _env()
    d = O.downtime_table({"active": O.map_scatter(env[env["mode"] == "active"], bins)}, [1.0])
    assert "wow_persistence_h" not in d.columns and d["downtime_per_trip_h"].iloc[0] == pytest.approx(2.0)


# ----------------------------------------------------------------------------- [operability] keys
SCATTER = "Hs_m,Tp_s,occurrences\n1.5,9.0,50\n3.0,8.5,30\n5.0,8.0,20\n"


def _spec(tmp_path, table: str):
    sc = tmp_path / "scatter.csv"
    sc.write_text(SCATTER)
    text = f"""
[run]
seed = 0
[operability]
modes = ["active", "constant"]
Hs = [2.0, 4.0]
Tp = [10.0]
speeds = [0.25, 0.5]
seeds = 300
dp_below_bar = 10.0
dp_above_bar = 15.0
scatter = "{sc}"
{table}
"""
    return O.parse_operability(config_from_dict(tomllib.loads(text), name="op"))


def test_hindcast_keys(tmp_path):
    assert _spec(tmp_path, 'hindcast = "none"').hindcast is None
    s = _spec(tmp_path, "")            # the default: a synthetic series from the scatter diagram
    assert s.hindcast is not None and s.hindcast_info["persistence_h"] == 18.0
    s = _spec(tmp_path, 'hindcast = "synthetic"\npersistence_h = 12.0\nhindcast_hours = 300.0\nhindcast_seed = 4')
    assert len(s.hindcast) == 100 and s.hindcast_info["persistence_h"] == 12.0
    assert set(s.hindcast["Hs_m"]) <= {1.5, 3.0, 5.0}
    s = _spec(tmp_path, 'hindcast = "default"')
    assert len(s.hindcast) == 14610
    h = tmp_path / "h.csv"
    h.write_text("time_h,Hs_m,Tp_s\n0,1,8\n1,2,9\n2,1,8\n")
    assert len(_spec(tmp_path, f'hindcast = "{h}"').hindcast) == 3


@pytest.mark.parametrize("table, key, words", [
    ('hindcast = "synthetic"\npersistence_h = -1.0', "operability.persistence_h", "[0, 10000]"),
    ('hindcast = "synthetic"\nhindcast_dt_h = 0.0', "operability.hindcast_dt_h", "(0, 24]"),
    ('hindcast = "synthetic"\nhindcast_hours = 1.0', "operability.hindcast_hours", "steps"),
    ('hindcast = "synthetic"\nhindcast_seed = -2', "operability.hindcast_seed", ">= 0"),
    ('hindcast = "none"\npersistence_h = 12.0', "operability.persistence_h", "only to hindcast"),
    ('hindcast = "/no/such/hindcast.csv"', "operability.hindcast", "cannot read"),
    ("hindcast = 3", "operability.hindcast", "synthetic"),
])
def test_hindcast_key_errors(tmp_path, table, key, words):
    with pytest.raises(ConfigError) as e:
        _spec(tmp_path, table)
    assert e.value.key == key and words in str(e.value) and "\n" not in str(e.value)


def test_bad_hindcast_file_names_the_key_and_line(tmp_path):
    h = tmp_path / "gap.csv"
    h.write_text("time_h,Hs_m,Tp_s\n0,1,8\n3,1,8\n9,1,8\n")
    with pytest.raises(ConfigError) as e:
        _spec(tmp_path, f'hindcast = "{h}"')
    assert e.value.key == "operability.hindcast" and "line 4" in str(e.value) and "\n" not in str(e.value)
