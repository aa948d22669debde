"""Operability (:mod:`jaxtrip.engines.operability`, ``jaxtrip operability``).

* the one-sided Clopper-Pearson bound against scipy's beta quantile, against the values of the
  hand-written bound it replaced, its 0-in-n closed form and the realisations it needs (299 for
  1 % at 95 %);
* the safe-speed search on a synthetic logistic exceedance model (expected and drawn counts),
  non-monotone counts, nothing passing;
* the scatter-diagram weighting on a hand-computed 4-bin diagram (fractions, trip time,
  downtime, the saving), the Tz -> Tp factor, malformed scatter files;
* [operability] validation: windows, epsilon / confidence, modes, speeds that do not fit the
  stand, unknown keys, all before any compute;
* one tiny end-to-end run (1 mode, 1 sea state, 2 speeds, 2 seeds, 3 m stands), also resumed.
"""
from __future__ import annotations

import json
import math
import os
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import special, stats

from jaxtrip import cli
from jaxtrip.engines import operability as O
from jaxtrip.config import ConfigError
from engine_configs import config_from_dict

SCATTER = """\
# a hand-made diagram for the tests
Hs_m,Tp_s,occurrences
1.5,9.0,50
3.0,8.5,30
4.0,10.0,10
5.0,8.0,10
"""


@pytest.fixture(autouse=True)
def _keep_xla_flags(monkeypatch):
    """cli.main may split the CPU into host devices through XLA_FLAGS; keep that from leaking
    into later tests of this process."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.setattr(cli, "use_host_cores", lambda n=None: 0)


@pytest.fixture
def scatter_file(tmp_path):
    p = tmp_path / "scatter.csv"
    p.write_text(SCATTER)
    return p


def base_text(scatter: Path, extra: str = "", table: str = "") -> str:
    return f"""\
{extra}
[run]
seed = 0
[operability]
modes = ["active", "constant"]
Hs = [2.0, 4.0]
Tp = [10.0]
speeds = [0.25, 0.5, 1.0]
seeds = 300
dp_below_bar = 10.0
dp_above_bar = 15.0
scatter = "{scatter}"
{table}
"""


def cfg_of(text: str, overrides=()):
    return config_from_dict(tomllib.loads(text), name="op", overrides=list(overrides))


def spec_of(scatter: Path, overrides=(), extra: str = "", table: str = ""):
    return O.parse_operability(cfg_of(base_text(scatter, extra, table), overrides))


# ----------------------------------------------------------------------------------------------
# statistics

@pytest.mark.parametrize("conf", [0.9, 0.95, 0.99])
def test_clopper_pearson_against_scipy(conf):
    for n in (1, 2, 5, 13, 50, 300, 1000, 4000):
        for k in sorted({0, 1, 2, 3, n // 7, n // 2, n - 1, n}):
            if not 0 <= k <= n:
                continue
            got = O.clopper_pearson_upper(k, n, conf)
            ref = 1.0 if k == n else float(stats.beta.ppf(conf, k + 1, n - k))
            assert got == pytest.approx(ref, rel=1e-9, abs=1e-13), (k, n, conf)


def test_betainc_against_scipy():
    for a, b, x in [(1.0, 1.0, 0.3), (2.0, 5.0, 0.1), (8.0, 293.0, 0.02), (0.5, 0.5, 0.9), (150.0, 151.0, 0.5)]:
        assert O.betainc(a, b, x) == pytest.approx(float(special.betainc(a, b, x)), rel=1e-11, abs=1e-15)


def test_zero_exceedance_closed_form_and_n_needed():
    for n in (1, 10, 299, 1000):
        assert O.clopper_pearson_upper(0, n, 0.95) == pytest.approx(1 - 0.05 ** (1 / n), rel=1e-12)
    assert O.n_needed(0.01, 0.95) == 299
    assert O.clopper_pearson_upper(0, 299, 0.95) <= 0.01 < O.clopper_pearson_upper(0, 298, 0.95)
    assert O.n_needed(0.05, 0.95) == math.ceil(math.log(0.05) / math.log(0.95))
    assert O.clopper_pearson_upper(7, 7) == 1.0
    with pytest.raises(ValueError):
        O.clopper_pearson_upper(3, 2)


#: (k, n, confidence, bound) of the hand-written bound this package had before scipy (bisection on
#: a continued-fraction incomplete beta, to ~1e-15), computed once: scipy's beta quantile must
#: give the same numbers.
OLD_CLOPPER_PEARSON = [
    (0, 1, 0.9, 0.9), (1, 1, 0.9, 1.0), (0, 13, 0.9, 0.16232235993170813), (1, 13, 0.9, 0.2678357079703235),
    (2, 13, 0.9, 0.35977620464238713), (3, 13, 0.9, 0.4442633819221542), (6, 13, 0.9, 0.6691408196780064),
    (12, 13, 0.9, 0.9919280991193289), (13, 13, 0.9, 1.0), (0, 299, 0.9, 0.00767137711674496),
    (1, 299, 0.9, 0.012946395340268868), (2, 299, 0.9, 0.017701741914420754), (3, 299, 0.9, 0.02220650754295983),
    (42, 299, 0.9, 0.1697046652116474), (149, 299, 0.9, 0.5369753330164069), (298, 299, 0.9, 0.9996476857706909),
    (299, 299, 0.9, 1.0), (0, 1000, 0.9, 0.002299936177446683), (1, 1000, 0.9, 0.0038841043983954826),
    (2, 1000, 0.9, 0.005313485364030424), (3, 1000, 0.9, 0.0066684953370672595),
    (142, 1000, 0.9, 0.15717322128969036), (500, 1000, 0.9, 0.5207490091502227), (999, 1000, 0.9, 0.999894645034566),
    (1000, 1000, 0.9, 1.0), (0, 1, 0.95, 0.95), (1, 1, 0.95, 1.0), (0, 13, 0.95, 0.20581666518655062),
    (1, 13, 0.95, 0.3163397647627293), (2, 13, 0.95, 0.410098604833816), (3, 13, 0.95, 0.4946497301513655),
    (6, 13, 0.95, 0.7129509972056103), (12, 13, 0.95, 0.9960621357723558), (13, 13, 0.95, 1.0),
    (0, 299, 0.95, 0.009969146792899269), (1, 299, 0.95, 0.01576678312761226), (2, 299, 0.95, 0.020905416104255448),
    (3, 299, 0.95, 0.025726467406896436), (42, 299, 0.95, 0.17786169043544886), (149, 299, 0.95, 0.5474152680101576),
    (298, 299, 0.95, 0.9998284652342133), (299, 299, 0.95, 1.0), (0, 1000, 0.95, 0.002991249545095295),
    (1, 1000, 0.95, 0.004734993575497892), (2, 1000, 0.95, 0.006282284546723194),
    (3, 1000, 0.95, 0.007735244718479084), (142, 1000, 0.95, 0.1614384781030851),
    (500, 1000, 0.95, 0.5264822687643069), (999, 1000, 0.95, 0.9999487080210909), (1000, 1000, 0.95, 1.0),
    (0, 1, 0.99, 0.99), (1, 1, 0.99, 1.0), (0, 13, 0.99, 0.2982961713296171), (1, 13, 0.99, 0.41282652663732167),
    (2, 13, 0.99, 0.5061707179803556), (3, 13, 0.99, 0.5877588828021598), (6, 13, 0.99, 0.7871226749936864),
    (12, 13, 0.99, 0.9992271960089778), (13, 13, 0.99, 1.0), (0, 299, 0.99, 0.015283904206622597),
    (1, 299, 0.99, 0.021993669083748113), (2, 299, 0.99, 0.027814067218299154), (3, 299, 0.99, 0.03320211556956165),
    (42, 299, 0.99, 0.19368403552709745), (149, 299, 0.99, 0.5669092963722897), (298, 299, 0.99, 0.9999663874015261),
    (299, 299, 0.99, 1.0), (0, 1000, 0.99, 0.004594582648473036), (1, 1000, 0.99, 0.006619668395647427),
    (2, 1000, 0.99, 0.008379068264741552), (3, 1000, 0.99, 0.010009791991707484),
    (142, 1000, 0.99, 0.16960234549793674), (500, 1000, 0.99, 0.5372219332390009),
    (999, 1000, 0.99, 0.9999899497146507), (1000, 1000, 0.99, 1.0),
]


def test_clopper_pearson_is_the_old_hand_written_bound():
    for k, n, conf, old in OLD_CLOPPER_PEARSON:
        got = O.clopper_pearson_upper(k, n, conf)
        assert got == pytest.approx(old, rel=1e-9, abs=1e-13), (k, n, conf)
        if k == 0:
            assert got == pytest.approx(-math.expm1(math.log1p(-conf) / n), rel=1e-12), (n, conf)


# ----------------------------------------------------------------------------------------------
# safe speed

SPEEDS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5)


def logistic(v, v50, width=0.1):
    return 1.0 / (1.0 + np.exp(-(np.asarray(v) - v50) / width))


def counts_table(cells, n, draw=None):
    """cells: {(mode, Hs): v50}; expected counts round(n p) or binomial draws."""
    rows = []
    for (mode, hs), v50 in cells.items():
        for v in SPEEDS:
            p = float(logistic(v, v50))
            k = int(draw.binomial(n, p)) if draw is not None else round(n * p)
            rows.append({"mode": mode, "Hs": hs, "Tp": 10.0, "v_peak": v, "k": k, "n": n})
    return pd.DataFrame(rows)


def test_safe_speed_on_a_logistic_model():
    # v50 = 1.5: p(0.75) = 5.5e-4 (k = 1 of 1000), p(1.0) = 6.7e-3 (k = 7: estimate passes,
    # the 95 % bound 0.0129 does not), p(1.25) = 0.076
    cells = {("active", 2.0): 1.5, ("active", 4.0): 1.25, ("constant", 2.0): 0.25 - 0.1 * math.log(0.001 / 0.999)}
    c = counts_table(cells, 1000)
    ub = O.safe_speeds(c, 0.01, criterion="upper_bound", confidence=0.95)
    est = O.safe_speeds(c, 0.01, criterion="estimate")

    def get(env, m, h):
        return env[(env["mode"] == m) & (env["Hs"] == h)].iloc[0]

    assert get(ub, "active", 2.0)["v_safe_m_s"] == 0.75
    assert get(est, "active", 2.0)["v_safe_m_s"] == 1.0
    assert get(ub, "active", 2.0)["first_failing_v_m_s"] == 1.0
    assert get(ub, "active", 2.0)["p_exceed_upper"] == pytest.approx(stats.beta.ppf(0.95, 2, 999), rel=1e-9)
    assert get(ub, "active", 4.0)["v_safe_m_s"] == 0.5        # shifted by one candidate
    # constant: p(0.25) = 0.001 (k = 1: estimate and the bound 0.0047 pass), p(0.5) = 0.012 (k = 12)
    assert get(est, "constant", 2.0)["v_safe_m_s"] == 0.25
    assert get(ub, "constant", 2.0)["v_safe_m_s"] == 0.25
    # with drawn counts the bound is never above the true limit (fastest v with p(v) <= eps)
    rng = np.random.default_rng(12345)
    drawn = counts_table(cells, 3000, draw=rng)
    env = O.safe_speeds(drawn, 0.01, criterion="upper_bound")
    for (m, h), v50 in cells.items():
        true = max([v for v in SPEEDS if logistic(v, v50) <= 0.01], default=0.0)
        assert get(env, m, h)["v_safe_m_s"] <= true
        assert get(env, m, h)["v_safe_m_s"] in (0.0, *SPEEDS)


def test_non_monotone_counts_are_conservative_and_nothing_passing_gives_zero():
    rows = [("active", 2.0, v, k) for v, k in zip(SPEEDS, [0, 9, 0, 0, 0, 40])]
    rows += [("active", 4.0, v, 50) for v in SPEEDS]
    c = pd.DataFrame([{"mode": m, "Hs": h, "Tp": 10.0, "v_peak": v, "k": k, "n": 300, "trip_time_s_mean": 100.0 / v}
                      for m, h, v, k in rows])
    env = O.safe_speeds(c, 0.01, criterion="estimate", n_stands=2, trip_stands=60)
    a = env[env["Hs"] == 2.0].iloc[0]
    assert a["v_safe_m_s"] == 0.25 and a["first_failing_v_m_s"] == 0.5   # 0.75..1.25 pass but 0.5 failed
    assert a["p_exceed_estimate"] == 0.0
    assert a["trip_time_h"] == pytest.approx(60 * (100.0 / 0.25) / 2 / 3600)
    b = env[env["Hs"] == 4.0].iloc[0]
    assert b["v_safe_m_s"] == 0.0 and math.isnan(b["p_exceed_upper"]) and b["trip_time_h"] == math.inf
    assert b["first_failing_v_m_s"] == 0.25
    # the same counts, shuffled: a pure function of the table
    env2 = O.safe_speeds(c.sample(frac=1.0, random_state=3), 0.01, criterion="estimate", n_stands=2, trip_stands=60)
    pd.testing.assert_frame_equal(env.sort_values(["Hs"]).reset_index(drop=True),
                                  env2.sort_values(["Hs"]).reset_index(drop=True))


def test_count_exceedances_rules():
    df = pd.DataFrame({
        "mode": ["active"] * 5, "Hs": [2.0] * 5, "Tp": [10.0] * 5, "v_peak": [0.5] * 5, "seed": range(5),
        "status": ["ok", "ok", "ok", "diverged", "ok"],
        "p_min_rel_bar": [-5.0, -10.5, -3.0, np.nan, -9.99], "p_max_rel_bar": [3.0, 4.0, 15.5, np.nan, 14.9],
        "trip_time_s": [100.0, 100.0, 100.0, np.nan, 100.0]})
    c = O.count_exceedances(df, 10.0, 15.0, 0.95, 0.01)
    r = c.iloc[0]
    assert (r["k"], r["n"], r["k_below"], r["k_above"], r["n_diverged"]) == (3, 5, 1, 1, 1)
    assert r["estimate"] == 0.6 and not r["passes"] and pd.isna(r["k_slips"])
    assert r["trip_time_s_mean"] == 100.0 and r["p_min_rel_bar_worst"] == -10.5


# ----------------------------------------------------------------------------------------------
# scatter diagram and downtime

def test_tz_to_tp_factor():
    assert O.tz_to_tp_factor(3.3) == pytest.approx(1.0 / 0.77768, rel=1e-4)
    assert O.tz_to_tp_factor(3.3) == pytest.approx(1.286, abs=5e-4)
    # gamma = 1 is the Pierson-Moskowitz spectrum: Tz / Tp = sqrt(m0 / m2) ratio ~ 0.710
    assert 1.0 / O.tz_to_tp_factor(1.0) == pytest.approx(0.7118, abs=2e-3)


def _envelope():
    rows = [  # mode, Hs, Tp, v_safe, trip_time_h
        ("active", 2.0, 8.0, 1.0, 2.0), ("active", 2.0, 12.0, 0.5, 4.0),
        ("active", 4.0, 8.0, 0.5, 4.0), ("active", 4.0, 12.0, 0.0, math.inf),
        ("constant", 2.0, 8.0, 0.5, 4.0), ("constant", 2.0, 12.0, 0.25, 8.0),
        ("constant", 4.0, 8.0, 0.0, math.inf), ("constant", 4.0, 12.0, 0.0, math.inf)]
    return pd.DataFrame(rows, columns=["mode", "Hs", "Tp", "v_safe_m_s", "trip_time_h"])


def test_scatter_weighting_by_hand(scatter_file):
    sc = O.load_scatter(scatter_file)
    assert sc.period == "Tp" and sc.tp_factor == 1.0
    assert list(sc.bins["probability"]) == pytest.approx([0.5, 0.3, 0.1, 0.1])
    env = _envelope()
    mapped = {m: O.map_scatter(env[env["mode"] == m], sc.bins) for m in ("active", "constant")}
    a = mapped["active"]
    # bin 1 (1.5 m, 9 s) -> (2, 8); bin 2 (3 m, 8.5 s) -> (4, 8); bin 3 (4 m, 10 s): Tp tie 8 / 12 -> the
    # lower v_safe, (4, 12); bin 4 (5 m) above the grid -> not operable
    assert list(a["Hs_grid"][:3]) == [2.0, 4.0, 4.0] and math.isnan(a["Hs_grid"].iloc[3])
    assert list(a["Tp_grid"][:3]) == [8.0, 8.0, 12.0]
    assert list(a["v_safe_m_s"]) == [1.0, 0.5, 0.0, 0.0]
    d = O.downtime_table(mapped, [0.5, 1.0], baseline="constant").set_index("mode")
    # active: operable 0.5 + 0.3; >= 1 m/s: 0.5; E[T|op] = (0.5 * 2 + 0.3 * 4) / 0.8 = 2.75 h;
    # downtime = 2.75 (1 / 0.8 - 1) = 0.6875 h
    assert d.loc["active", "frac_operable"] == pytest.approx(0.8)
    assert d.loc["active", "frac_v_ge_0.5_m_s"] == pytest.approx(0.8)
    assert d.loc["active", "frac_v_ge_1_m_s"] == pytest.approx(0.5)
    assert d.loc["active", "trip_time_operable_h"] == pytest.approx(2.75)
    assert d.loc["active", "downtime_per_trip_h"] == pytest.approx(0.6875)
    assert d.loc["active", "time_per_trip_h"] == pytest.approx(2.75 / 0.8)
    # constant: only bin 1 (0.5 m/s, 4 h): f = 0.5, downtime = 4 (1 / 0.5 - 1) = 4 h
    assert d.loc["constant", "frac_operable"] == pytest.approx(0.5)
    assert d.loc["constant", "frac_v_ge_1_m_s"] == 0.0
    assert d.loc["constant", "downtime_per_trip_h"] == pytest.approx(4.0)
    assert d.loc["active", "downtime_saved_h"] == pytest.approx(4.0 - 0.6875)
    assert d.loc["constant", "downtime_saved_h"] == 0.0
    # never operable: infinite downtime
    env0 = env.assign(v_safe_m_s=0.0)
    d0 = O.downtime_table({"x": O.map_scatter(env0[env0["mode"] == "active"], sc.bins)}, [0.5])
    assert d0.iloc[0]["frac_operable"] == 0.0 and d0.iloc[0]["downtime_per_trip_h"] == math.inf


def test_tz_scatter_and_probability_column(tmp_path):
    p = tmp_path / "tz.csv"
    p.write_text("# source line\n\nHs_m,Tz_s,probability\n1.5,7.0,0.25\n2.5,8.0,0.75\n")
    sc = O.load_scatter(p, gamma=3.3)
    assert sc.period == "Tz" and sc.comments == ("source line",)
    assert list(sc.bins["Tp_s"]) == pytest.approx([7.0 * O.tz_to_tp_factor(3.3), 8.0 * O.tz_to_tp_factor(3.3)])
    assert list(sc.bins["probability"]) == pytest.approx([0.25, 0.75])


def test_shipped_scatter_loads():
    sc = O.load_scatter(O.DEFAULT_SCATTER)
    assert sc.bins["probability"].sum() == pytest.approx(1.0) and len(sc.bins) > 10 and sc.comments


@pytest.mark.parametrize("text, message", [
    ("# only a comment\n", "no header"),
    ("Hs,Tz_s,occurrences\n1,2,3\n", "no Hs_m column"),
    ("Hs_m,Tz_s,Tp_s,occurrences\n1,2,3,4\n", "exactly one period column"),
    ("Hs_m,Tz_s,occurrences,probability\n1,2,3,4\n", "exactly one weight column"),
    ("Hs_m,Tz_s,occurrences\n1,2,-3\n", "negative occurrences"),
    ("Hs_m,Tz_s,occurrences\n1,2,3\n1,2,4\n", "already on line 2"),
    ("Hs_m,Tz_s,occurrences\n1,two,3\n", "line 2: not a number"),
    ("Hs_m,Tz_s,occurrences\n1,2\n", "2 fields"),
    ("Hs_m,Tz_s,occurrences\n1,2,0\n", "sum to 0"),
    ("Hs_m,Tz_s,occurrences\n", "no bins"),
])
def test_malformed_scatter_rejected(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ConfigError) as ei:
        spec_of(p)
    assert ei.value.key == "operability.scatter" and message in str(ei.value)


def test_missing_scatter_file(tmp_path):
    with pytest.raises(ConfigError, match="'operability.scatter' = .*not found"):
        spec_of(tmp_path / "nope.csv")


# ----------------------------------------------------------------------------------------------
# validation of [operability]

def test_parse_defaults_and_emw_window(scatter_file):
    s = spec_of(scatter_file)
    assert s.modes == ("active", "constant") and s.Hs == (2.0, 4.0) and s.speeds == (0.25, 0.5, 1.0)
    assert s.n == 300 and s.seeds[0] == 0 and s.criterion == "upper_bound" and s.baseline == "constant"
    assert s.thresholds == s.speeds and s.trip_stands == math.ceil(1600 / 30) and s.n_needed == 299
    assert not s.warnings
    assert s.window["p_static_bar"] == pytest.approx((1e5 + 1060 * 9.81 * 1640) / 1e5)
    s2 = O.parse_operability(cfg_of(base_text(scatter_file).replace("dp_below_bar = 10.0\ndp_above_bar = 15.0",
                                                                    "pore_emw_sg = 1.0\nfrac_emw_sg = 1.15")))
    g_tvd = 9.81 * 1640 * 1000 / 1e5          # bar per sg
    assert s2.dp_below_bar == pytest.approx(0.06 * g_tvd, rel=1e-6)
    assert s2.dp_above_bar == pytest.approx(0.09 * g_tvd, rel=1e-6)
    assert s2.window["source"] == "emw"


def test_too_few_seeds_warns(scatter_file):
    s = spec_of(scatter_file, ["operability.seeds=20"])
    assert s.warnings and "299" in s.warnings[0] and "no speed can pass" in s.warnings[0]
    assert not spec_of(scatter_file, ["operability.seeds=20", "operability.criterion=estimate"]).warnings


def test_mpd_mode_is_accepted_with_the_rcd(scatter_file):
    """MPD modes run in operability (issue 16): the window applies to the deviation from each
    mode's own static pressure (results/operability_mpd/)."""
    s = spec_of(scatter_file, ['operability.modes=["active", "active_mpd"]', "mpd.rcd=true"])
    assert s.modes == ("active", "active_mpd")


@pytest.mark.parametrize("sets, key, message", [
    (["operability.dp_below_bar=-5.0"], "operability.dp_below_bar", "must be > 0 bar"),
    (["operability.dp_above_bar=0.0"], "operability.dp_above_bar", "must be > 0 bar"),
    (["operability.dp_above_bar=nan"], "operability.dp_above_bar", "must be finite"),
    (["operability.dp_below_bar=inf", "operability.dp_above_bar=inf"], "operability.dp_above_bar", "unlimited"),
    (["operability.pore_emw_sg=1.0", "operability.frac_emw_sg=1.2"], "operability.pore_emw_sg", "not both"),
    (["operability.seeds=0"], "operability.seeds", ">= 1"),
    (["operability.epsilon=0.0"], "operability.epsilon", "strictly between 0 and 1"),
    (["operability.epsilon=1.0"], "operability.epsilon", "strictly between 0 and 1"),
    (["operability.epsilon=1.5"], "operability.epsilon", "strictly between 0 and 1"),
    (["operability.confidence=1.0"], "operability.confidence", "strictly between 0 and 1"),
    (['operability.modes=["active", "passive"]'], "operability.modes", "unknown mode"),
    (['operability.criterion="mean"'], "operability.criterion", '"upper_bound", "estimate"'),
    (["operability.speeds=[]"], "operability.speeds", "empty"),
    (["operability.speeds=[0.5, 0.25]"], "operability.speeds", "strictly increasing"),
    (["operability.speeds=[-0.5, 0.5]"], "operability.speeds", "> 0 m/s"),
    (["operability.speeds=[0.5, 2.0]"], "operability.speeds", "too short for trip.v_peak = 2"),
    (["operability.Hs=[2.0, -1.0]"], "operability.Hs", ">= 0"),
    (["operability.Tp=[10.0, 10.0]"], "operability.Tp", "distinct"),
    (['operability.baseline="active_cmc"'], "operability.baseline", "one of operability.modes"),
    (["operability.tz_gamma=9.0"], "operability.tz_gamma", "[1, 7]"),
    (["operability.trip_stands=0"], "operability.trip_stands", ">= 1"),
    (["operability.speed_thresholds=[0.0]"], "operability.speed_thresholds", "> 0"),
])
def test_bad_tables_rejected(scatter_file, sets, key, message):
    with pytest.raises(ConfigError) as ei:
        spec_of(scatter_file, sets)
    assert ei.value.key == key, str(ei.value)
    assert message in str(ei.value) and str(ei.value).startswith(f"'{key}' = ")
    assert "\n" not in str(ei.value)


@pytest.mark.parametrize("window, key, message", [
    ("pore_emw_sg = 1.2\nfrac_emw_sg = 1.1", "operability.frac_emw_sg", "lower bound above the upper"),
    ("pore_emw_sg = 1.10\nfrac_emw_sg = 1.3", "operability.pore_emw_sg", "below the mud's static equivalent density"),
    ("pore_emw_sg = 0.9\nfrac_emw_sg = 1.05", "operability.frac_emw_sg", "above the mud's static equivalent density"),
    ("pore_emw_sg = 0.9", "operability.frac_emw_sg", "missing"),
    ("dp_below_bar = 10.0", "operability.dp_above_bar", "missing"),
    ("", "operability.dp_below_bar", "no pressure window"),
])
def test_bad_windows_rejected(scatter_file, window, key, message):
    text = base_text(scatter_file).replace("dp_below_bar = 10.0\ndp_above_bar = 15.0", window)
    with pytest.raises(ConfigError) as ei:
        O.parse_operability(cfg_of(text))
    assert ei.value.key == key and message in str(ei.value), str(ei.value)


def test_unknown_key_sweep_table_and_missing_table(scatter_file):
    with pytest.raises(ConfigError, match="did you mean 'operability.epsilon'"):
        spec_of(scatter_file, ["operability.epsilonn=0.1"])
    with pytest.raises(ConfigError, match="remove the \\[sweep\\] table"):
        O.parse_operability(cfg_of(base_text(scatter_file) + "[sweep]\nHs = [1.0]\n"))
    with pytest.raises(ConfigError, match="needs an \\[operability\\] table"):
        O.parse_operability(cfg_of("a_peak = 0.25\n"))


def test_cli_help_and_bad_config_exit_2(tmp_path, scatter_file, capsys):
    with pytest.raises(SystemExit) as ei:
        cli.main(["operability", "--help"])
    assert ei.value.code == 0
    out = capsys.readouterr().out
    for w in ("usage: jaxtrip operability", "CONFIG.toml", "--resume", "--set", "examples:", *O.OPERABILITY_KEYS):
        assert w in out
    p = tmp_path / "bad.toml"
    p.write_text(base_text(scatter_file).replace("seeds = 300", "seeds = 300\nepsilon = 1.5"))
    assert cli.main(["operability", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: 'operability.epsilon' = 1.5") and err.count("\n") == 1


def test_committed_config_parses():
    path = Path(__file__).resolve().parents[1] / "sweeps" / "operability.toml"
    from engine_configs import load_config

    s = O.parse_operability(load_config(path))
    assert s.n >= s.n_needed and s.modes == ("active", "constant") and s.n_stands >= 1


# ----------------------------------------------------------------------------------------------
# end to end

def test_end_to_end_and_resume(tmp_path, scatter_file):
    stands = '"trip.n_stands" = 2\n"trip.t_connection" = 2.0\n'
    text = f"""\
n_cells = 16
a_peak = 1.0
v_peak = 0.5             # the base config is validated too (the candidates replace it)
duration = 24.0          # >= every speed's trip: one compiled function for both speeds
"trip.stand_length" = 3.0
{stands}
[run]
title = "tiny operability"
seed = 0
[operability]
modes = ["active"]
Hs = [2.0]
Tp = [10.0]
speeds = [0.5, 0.8]
seeds = 2
criterion = "estimate"
epsilon = 0.5
dp_below_bar = 60.0      # wide enough for both speeds to pass: v_safe = 0.8 m/s
dp_above_bar = 60.0
trip_stands = 10
scatter = "{scatter_file}"
speed_thresholds = [0.5]
lanes = 2
duration_margin = 1.0
"""
    cfg = cfg_of(text)
    out = tmp_path / "op"
    res = O.run_operability(cfg, out, progress=False)
    for f in ("envelope.csv", "counts.csv", "downtime.csv", "scatter_mapped.csv", "tables.md", "safe_speed.png",
              "downtime.png", "config.resolved.toml", "manifest.json", "runs/v_0.5/summary.csv",
              "runs/v_0.8/summary.csv"):
        assert (out / f).is_file(), f
    env = pd.read_csv(out / "envelope.csv")
    for c in ("mode", "Hs", "Tp", "v_safe_m_s", "p_exceed_upper", "p_exceed_estimate", "n_realisations",
              "trip_time_h"):
        assert c in env.columns
    assert len(env) == 1 and env["v_safe_m_s"].iloc[0] == 0.8 and env["n_realisations"].iloc[0] == 2
    counts = pd.read_csv(out / "counts.csv")
    assert list(counts["v_peak"]) == [0.5, 0.8] and list(counts["n"]) == [2, 2]
    for c in ("mode", "Hs", "Tp", "k", "estimate", "upper_bound"):
        assert c in counts.columns
    assert counts["k_slips"].notna().all()
    summary = pd.read_csv(out / "runs/v_0.5/summary.csv")
    # trip time = 10 stands x the simulated time per stand (incl. its connection)
    mean = pd.read_csv(out / "runs/v_0.8/summary.csv")["trip_time_s"].mean()
    assert env["trip_time_h"].iloc[0] == pytest.approx(10 * mean / 2 / 3600, rel=1e-5)
    assert "p_slips_min_rel_bar" in summary.columns
    dt = pd.read_csv(out / "downtime.csv")
    for c in ("mode", "frac_operable", "frac_v_ge_0.5_m_s", "trip_time_operable_h", "downtime_per_trip_h",
              "downtime_saved_h"):
        assert c in dt.columns
    md = (out / "tables.md").read_text()
    assert "ln(1 - confidence) / ln(1 - epsilon) = 5" in md and "Tp = " not in md.split("## Scatter")[0]
    assert res.envelope["v_safe_m_s"].iloc[0] == env["v_safe_m_s"].iloc[0]
    man = json.loads((out / "manifest.json").read_text())
    assert man["compute_wall_time_s"] > 0 and man["peak_rss_MB"] > 0
    # resume: every chunk is on disk, so nothing is recomputed, the answer is the same and the
    # manifests keep the measurements of the run that computed it
    res2 = O.run_operability(cfg, out, resume=True, progress=False)
    pd.testing.assert_frame_equal(res.envelope, res2.envelope)
    for v in ("0.5", "0.8"):
        run_man = json.loads((out / f"runs/v_{v}/manifest.json").read_text())
        assert run_man["resumed"] and run_man["scenarios_computed_here"] == 0
        assert [r["scenarios_computed"] for r in run_man["compute_sessions"]] == [2]
    assert json.loads((out / "manifest.json").read_text())["compute_wall_time_s"] == man["compute_wall_time_s"]
    pd.testing.assert_frame_equal(res.downtime, res2.downtime)
