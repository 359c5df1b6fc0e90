"""Paired differences with bootstrap intervals over scenarios and attempts, McNemar's exact
test, the "first" rule and their table (``dct_drake.sweep.statistics``, ``tables``), on hand-made rows."""

import itertools
import math

import numpy as np
import pytest

from dct_drake.sweep import statistics as st
from dct_drake.sweep.tables import format_paired_table, format_tables, tables_main
from dct_drake.sweep.store import record_to_row, write_results_csv


def _row(method, scenario, attempt, *, success=True, duration_s=5.0, pe=2.0, exits=0,
         osoc=0, error="", split=None):
    row = {
        "scenario": scenario, "category": "mixed", "method": method, "attempt": attempt,
        "seed": attempt, "error": error, "success": success and not error,
        "duration_s": duration_s if success and not error else None,
        "position_error_mm": None if error else pe,
        "band_exits_controller": None if error else exits,
        "overshoot_oscillation": None if error else osoc,
    }
    if split is not None:
        row["split"] = split
    return row


def _pairs(differences, *, metric="duration_s", base=5.0):
    """Rows of methods "m" and "r" whose ``metric`` differs (m - r) by ``differences``:
    ``{scenario: [difference per attempt]}``."""
    rows = []
    for scenario, values in differences.items():
        for attempt, d in enumerate(values):
            keys = {"duration_s": "duration_s", "position_error_mm": "pe",
                    "band_exits_controller": "exits"}
            rows.append(_row("r", scenario, attempt, **{keys[metric]: base}))
            rows.append(_row("m", scenario, attempt, **{keys[metric]: base + d}))
    return rows


def _enumerated(differences):
    """The exact distribution of the crossed bootstrap mean (``crossed_bootstrap_means``):
    every ordered draw of K of the K scenarios and of A of the A attempts, equally likely, a
    value weighing its scenario's count times its attempt's; draws that meet in no value are
    redrawn (conditioned away). ``differences``: ``{scenario: [difference per attempt]}``.
    Returns (values, probabilities), values sorted."""
    cells = {(s, a): v for s, values in differences.items() for a, v in enumerate(values)}
    scenarios = list(differences)
    attempts = sorted({a for _, a in cells})
    k, n = len(scenarios), len(attempts)
    means, total = {}, 0.0
    for rows in itertools.product(range(k), repeat=k):
        for columns in itertools.product(range(n), repeat=n):
            weights = {key: rows.count(scenarios.index(key[0])) * columns.count(key[1])
                       for key in cells}
            w = sum(weights.values())
            if w == 0:
                continue
            mean = round(sum(weights[key] * cells[key] for key in cells) / w, 12)
            means[mean] = means.get(mean, 0.0) + 1.0
            total += 1.0
    values = sorted(means)
    return np.array(values), np.array([means[v] / total for v in values])


def _quantile(values, probabilities, q):
    """The smallest value whose CDF reaches q."""
    return values[np.searchsorted(np.cumsum(probabilities), q - 1e-12)]


def test_two_by_two_bootstrap_matches_its_enumerated_distribution():
    # Scenario a: differences 1 and 3 (attempts 0, 1); b: 6 and 10. Resampling scenarios alone,
    # a resample draws (a, a), (b, b) with probability 1/4 each (means 2 and 8) and a and b
    # with 1/2 (mean 5). Resampling the attempts too, (a, a) with attempts (0, 0) is the mean
    # 1, with probability 1/16, and (b, b) with (1, 1) is 10: the tails reach 1 and 10.
    differences = {"a": [1.0, 3.0], "b": [6.0, 10.0]}
    means = st.cluster_bootstrap_means([1, 3, 6, 10], ["a", "a", "b", "b"], n_boot=20000,
                                       seed=1)
    # 4 standard errors of a proportion near 1/2 over 20000 resamples: 0.014.
    for value, probability in ((2.0, 0.25), (5.0, 0.5), (8.0, 0.25)):
        assert np.mean(np.isclose(means, value)) == pytest.approx(probability, abs=0.014)
    d = st.paired_difference(_pairs(differences), method="m", reference="r",
                             metric="duration_s")
    assert (d.mean, d.pairs, d.clusters, d.dropped) == (5.0, 4, 2, 0)
    assert (d.low, d.high) == pytest.approx((1.0, 10.0))
    values, probabilities = _enumerated(differences)
    assert probabilities[0] == pytest.approx(1 / 16) and values[0] == 1.0
    crossed = st.crossed_bootstrap_means([1, 3, 6, 10], ["a", "a", "b", "b"], [0, 1, 0, 1],
                                         n_boot=20000, seed=1)
    for value, probability in zip(values, probabilities):
        assert np.mean(np.isclose(crossed, value)) == pytest.approx(probability, abs=0.014)
    # The exact CDF: 1/16 at 1, 3/16 at 2, 4/16 at 3, 6/16 at 3.5, 10/16 at 5 (the mean 5:
    # both scenarios drawn once and both attempts once, 1/2 x 1/2), 11/16 at 6, 13/16 at 6.5.
    # A 20 % interval lies inside the atom at 5; a 40 % one reaches 3.5 and 6.5.
    for confidence, interval in ((0.2, (5.0, 5.0)), (0.4, (3.5, 6.5))):
        d = st.paired_difference(_pairs(differences), method="m", reference="r",
                                 metric="duration_s", confidence=confidence)
        assert (d.low, d.high) == pytest.approx(interval)


def test_three_unequal_scenarios_bootstrap_percentiles_match_the_enumeration():
    differences = {"a": [0.0], "b": [3.0, 5.0], "c": [12.0]}
    values, probabilities = _enumerated(differences)
    cdf = np.cumsum(probabilities)
    for confidence in (0.45, 0.8, 0.96):
        tails = np.array([(1 - confidence) / 2, (1 + confidence) / 2])
        # The percentiles are well inside an atom of the exact distribution (no CDF step
        # within 5 Monte-Carlo standard errors of them at 10000 resamples), so the estimate is
        # that atom.
        standard_error = np.sqrt(tails * (1 - tails) / 10000)
        assert np.all(np.abs(cdf[:, None] - tails[None, :]) > 5 * standard_error)
        d = st.paired_difference(_pairs(differences), method="m", reference="r",
                                 metric="duration_s", confidence=confidence, seed=3)
        assert (d.low, d.high) == pytest.approx(
            [_quantile(values, probabilities, q) for q in tails], abs=1e-9)
    assert d.mean == pytest.approx(5.0)  # (0 + 3 + 5 + 12) / 4
    assert d.clusters == 3


def test_bootstrap_is_deterministic_per_seed_and_identical_clusters_have_no_spread():
    rows = _pairs({"a": [1.5, 1.5], "b": [1.5, 1.5], "c": [1.5, 1.5]})
    d = st.paired_difference(rows, method="m", reference="r", metric="duration_s")
    assert d.mean == pytest.approx(1.5)
    assert d.high - d.low == pytest.approx(0.0, abs=1e-12)
    assert d.low == pytest.approx(1.5)
    # Identical scenarios whose attempts differ alike: the spread is the attempts' alone
    # (draws (0, 0), (0, 1), (1, 1) of the two attempts: means 1, 1.5, 2).
    rows = _pairs({"a": [1.0, 2.0], "b": [1.0, 2.0], "c": [1.0, 2.0]})
    d = st.paired_difference(rows, method="m", reference="r", metric="duration_s")
    assert d.mean == pytest.approx(1.5)
    assert (d.low, d.high) == pytest.approx((1.0, 2.0))
    rows = _pairs({"a": [1.0, 2.0], "b": [4.0], "c": [-3.0, 0.5], "d": [7.0]})
    once = st.paired_difference(rows, method="m", reference="r", metric="duration_s", seed=7)
    again = st.paired_difference(rows[::-1], method="m", reference="r", metric="duration_s",
                                 seed=7)
    assert (once.low, once.high) == (again.low, again.high)
    values, clusters = [1.0, 2.0, 4.0, -3.0, 0.5, 7.0], list("aabccd")
    means = st.cluster_bootstrap_means(values, clusters, n_boot=500, seed=7)
    np.testing.assert_array_equal(
        means, st.cluster_bootstrap_means(values, clusters, n_boot=500, seed=7))
    assert not np.array_equal(
        means, st.cluster_bootstrap_means(values, clusters, n_boot=500, seed=8))
    # One scenario cannot show the spread between scenarios: no interval.
    single = st.paired_difference(_pairs({"a": [1.0, 5.0]}), method="m", reference="r",
                                  metric="duration_s")
    assert single.mean == 3.0 and math.isnan(single.low) and math.isnan(single.high)
    assert not single.excludes_zero


def test_clustering_widens_the_interval_of_correlated_attempts():
    # Each scenario shifts all its attempts alike: 4 scenario effects, 10 attempts each.
    rng = np.random.default_rng(0)
    differences = {name: list(effect + 0.05 * rng.standard_normal(10))
                   for name, effect in zip("abcd", (-1.0, 0.0, 1.0, 2.0))}
    d = st.paired_difference(_pairs(differences), method="m", reference="r",
                             metric="duration_s")
    values = [v for vs in differences.values() for v in vs]
    naive = st.percentile_interval(
        st.cluster_bootstrap_means(values, np.arange(len(values)), n_boot=10000, seed=0),
        0.95)
    assert d.pairs == 40 and d.clusters == 4
    assert d.low < d.mean < d.high and naive[0] < d.mean < naive[1]
    # The per-trial interval counts 40 independent trials where there are 4 scenarios: the
    # sd of the mean is sd/sqrt(40) against about sd/sqrt(4).
    assert d.high - d.low > 2.5 * (naive[1] - naive[0])
    assert naive[0] > 0.0 > d.low  # per trial it would wrongly exclude 0


def test_noise_shared_by_an_attempt_across_scenarios_widens_the_interval():
    # The camera noise of attempt a is the same in every scenario: here each attempt shifts
    # every scenario's difference alike (8 attempt effects, 20 scenarios). Resampling
    # scenarios alone sees 20 scenarios of the same mean and a narrow interval that excludes
    # 0; resampling the attempts too sees that there are only 8 draws of the noise.
    rng = np.random.default_rng(2)
    effects = np.array([-1.0, 1.2, -0.8, 0.9, 1.1, -0.7, 0.6, 0.3])
    differences = {f"s{i}": list(effects + 0.05 * rng.standard_normal(len(effects)))
                   for i in range(20)}
    values = [v for vs in differences.values() for v in vs]
    scenarios = [s for s, vs in differences.items() for _ in vs]
    attempts = [a for vs in differences.values() for a in range(len(vs))]
    by_scenario = st.percentile_interval(
        st.cluster_bootstrap_means(values, scenarios, n_boot=10000, seed=0), 0.95)
    d = st.paired_difference(_pairs(differences), method="m", reference="r",
                             metric="duration_s")
    assert d.mean == pytest.approx(np.mean(values))
    assert by_scenario[0] > 0.0 > d.low
    assert d.high - d.low > 10 * (by_scenario[1] - by_scenario[0])
    # The attempts' own bootstrap (8 means, resampled) is about what the crossed one gives.
    attempt_only = st.percentile_interval(
        st.cluster_bootstrap_means(values, attempts, n_boot=10000, seed=0), 0.95)
    assert (d.low, d.high) == pytest.approx(attempt_only, abs=0.1)


def test_with_one_attempt_the_crossed_bootstrap_is_the_scenario_bootstrap():
    values, scenarios = [1.0, 2.0, 4.0, -3.0, 0.5, 7.0], list("aabccd")
    np.testing.assert_allclose(
        st.crossed_bootstrap_means(values, scenarios, [0] * 6, n_boot=500, seed=4),
        st.cluster_bootstrap_means(values, scenarios, n_boot=500, seed=4))


def test_a_resample_of_no_value_is_drawn_again():
    # a has only attempt 0, b only attempt 1: a draw of (a, a) with (1, 1) meets no value.
    means = st.crossed_bootstrap_means([1.0, 5.0], ["a", "b"], [0, 1], n_boot=4000, seed=0)
    assert len(means) == 4000 and np.all(np.isfinite(means))
    assert set(np.round(means, 9)) == {1.0, 3.0, 5.0}


def test_failed_and_raised_trials_drop_their_pairs_and_are_counted():
    rows = [
        _row("r", "a", 0, duration_s=5.0, pe=2.0, exits=1),
        _row("m", "a", 0, duration_s=4.0, pe=1.0, exits=0),
        _row("r", "a", 1, duration_s=6.0, pe=3.0, exits=2),
        _row("m", "a", 1, success=False, pe=40.0, exits=5),         # m failed
        _row("r", "b", 0, success=False, pe=30.0, exits=3),         # r failed
        _row("m", "b", 0, duration_s=3.0, pe=2.5, exits=1),
        _row("r", "b", 1, duration_s=7.0, pe=1.0, exits=0),
        _row("m", "b", 1, error="RuntimeError: boom"),               # m raised
        _row("r", "c", 0, duration_s=2.0, pe=1.0, exits=0),         # m has no trial (c, 0)
    ]
    duration = st.paired_difference(rows, method="m", reference="r", metric="duration_s")
    # Only (a, 0) has both successes: Dur. 4 - 5.
    assert (duration.pairs, duration.dropped, duration.mean) == (1, 3, -1.0)
    pe = st.paired_difference(rows, method="m", reference="r", metric="position_error_mm")
    assert (pe.pairs, pe.dropped, pe.mean) == (1, 3, -1.0)
    # Exits count on failed trials too, not on the one that raised: (0-1, 5-2, 1-3).
    exits = st.paired_difference(rows, method="m", reference="r",
                                 metric="band_exits_controller")
    assert (exits.pairs, exits.dropped) == (3, 1)
    assert exits.mean == pytest.approx(0.0)
    assert exits.clusters == 2
    # Success over every paired trial, a raised trial a failure: m (1, 0, 1, 0), r (1, 1, 0, 1).
    success = st.paired_difference(rows, method="m", reference="r", metric="success")
    assert (success.pairs, success.dropped, success.mean) == (4, 0, -0.25)
    # A non-finite value is missing too.
    rows[1] = dict(rows[1], band_exits_controller=math.inf)
    assert st.paired_difference(rows, method="m", reference="r",
                                metric="band_exits_controller").dropped == 2
    with pytest.raises(ValueError, match="'nope' has no trials"):
        st.paired_difference(rows, method="nope", reference="r", metric="success")
    with pytest.raises(ValueError, match="confidence"):
        st.paired_difference(rows, method="m", reference="r", metric="success", confidence=1)


def test_mcnemar_exact_p_values_by_hand():
    assert st.mcnemar_p(0, 5) == pytest.approx(0.0625)            # 2 / 32
    assert st.mcnemar_p(1, 9) == pytest.approx(0.021484375)       # 2 * 11 / 1024
    assert st.mcnemar_p(9, 1) == pytest.approx(0.021484375)
    assert st.mcnemar_p(4, 4) == 1.0 and st.mcnemar_p(0, 0) == 1.0
    assert st.mcnemar_p(2, 6) == pytest.approx(2 * (1 + 8 + 28) / 256)

    def rows_with(b, c, both=3, neither=2):
        rows, attempt = [], 0
        for m_ok, r_ok, n in ((True, False, b), (False, True, c), (True, True, both),
                              (False, False, neither)):
            for _ in range(n):
                scenario = "ab"[attempt % 2]
                rows.append(_row("m", scenario, attempt, success=m_ok))
                rows.append(_row("r", scenario, attempt, success=r_ok))
                attempt += 1
        return rows

    for (b, c), p in (((0, 5), 0.0625), ((1, 9), 0.021484375), ((3, 3), 1.0), ((0, 0), 1.0)):
        test = st.mcnemar_exact(rows_with(b, c), method="m", reference="r")
        assert (test.b, test.c, test.pairs) == (b, c, b + c + 5)
        assert test.p_value == pytest.approx(p)
    # A trial that raised is a failure.
    rows = [_row("m", "a", 0, error="RuntimeError: x"), _row("r", "a", 0)]
    assert (st.mcnemar_exact(rows, method="m", reference="r").c) == 1


def _three_methods():
    """best is faster than fast by about 1 s and than slow by 3 s in every scenario (a little
    spread); fast beats slow too. On success, best always succeeds, the others fail one
    trial in two, alternating over scenarios and attempts (failures that fell on the same
    attempts in every scenario would be one attempt's noise, which the crossed bootstrap
    rightly counts once per attempt)."""
    rows = []
    for i, scenario in enumerate("abcdef"):
        for attempt in range(4):
            jitter = 0.1 * ((i + attempt) % 3)
            rows.append(_row("best", scenario, attempt, duration_s=3.0 + jitter))
            rows.append(_row("fast", scenario, attempt, duration_s=4.0 + jitter * 2,
                             success=(i + attempt) % 2 == 0))
            rows.append(_row("slow", scenario, attempt, duration_s=6.0 + jitter,
                             success=(i + attempt) % 2 == 1))
    return rows


def test_first_only_where_every_interval_excludes_zero_in_its_favour():
    rows = _three_methods()
    assert st.first_on(rows, method="best", metric="duration_s")
    assert not st.first_on(rows, method="fast", metric="duration_s")  # slower than best
    assert not st.first_on(rows, method="slow", metric="duration_s")
    # Higher is better on success: best succeeds in every trial, the others in half.
    assert st.first_on(rows, method="best", metric="success")
    assert not st.first_on(rows, method="slow", metric="success")
    # With the direction reversed the same intervals are against best.
    assert not st.first_on(rows, method="best", metric="duration_s", higher_is_better=True)
    # Against one method whose interval includes 0, best is not first: a twin of best, a
    # little slower in one scenario only.
    twin = [dict(r, method="twin") for r in rows if r["method"] == "best"]
    twin[0] = dict(twin[0], duration_s=twin[0]["duration_s"] + 0.3)
    d = st.paired_difference(rows + twin, method="best", reference="twin", metric="duration_s")
    assert d.low <= 0.0 <= d.high
    assert not st.first_on(rows + twin, method="best", metric="duration_s")
    assert st.first_on(rows + twin, method="best", metric="duration_s", others=["fast"])
    assert not st.first_on(rows, method="best", metric="duration_s", others=["best"])
    with pytest.raises(ValueError, match="say whether higher is better"):
        st.first_on(rows, method="best", metric="held_s")


def test_paired_table_shows_intervals_pairs_mcnemar_and_the_first():
    rows = _three_methods()
    lines = format_paired_table(rows, "best", n_boot=2000)
    assert lines[0] == ("| Method | Δ Dur. (s) | Δ PE (mm) | Δ Exits (ctrl.) | Δ OS/OC | "
                        "Δ SR (pp) | b / c | McNemar p |")
    cells = {line.split("|")[1].strip(): [c.strip() for c in line.strip("|").split("|")]
             for line in lines if line.startswith("| ")}
    fast = cells["fast"]
    # fast - best on Dur. over the 12 trials both succeeded (of 24 paired): 1 + jitter.
    d = st.paired_difference(rows, method="fast", reference="best", metric="duration_s",
                             n_boot=2000)
    assert fast[1] == f"**{d.mean:+.2f}** [{d.low:+.2f}, {d.high:+.2f}] (12/24)"
    assert d.low > 0
    # PE equal everywhere: a zero difference, not bold, over the 12 pairs.
    assert fast[2] == "+0.00 [+0.00, +0.00] (12/24)"
    # SR: fast succeeds 12 of 24, best 24: -50 pp; b / c = 0 / 12, p = 2 / 2^12.
    d = st.paired_difference(rows, method="fast", reference="best", metric="success",
                             n_boot=2000)
    assert fast[5] == f"**-50.0** [{100 * d.low:+.1f}, {100 * d.high:+.1f}] (24/24)"
    assert d.high < 0
    assert fast[6:] == ["0 / 12", f"{2 / 4096:.3g}"]
    assert "best" not in cells
    text = "\n".join(lines)
    assert "First (" in text and "Dur.: best" in text and "SR: best" in text
    assert "PE: none" in text


def test_tables_say_the_split_and_refuse_mixed_splits(tmp_path, capsys):
    rows = _three_methods()
    text = format_tables(rows, reference="best", n_boot=500)
    assert "Split: **dev** (seed = scenario seed + attempt" in text
    assert "## Paired differences against best (intervals by scenario and attempt)" in text
    assert "## Against best (paired by trial)" in text  # the ablation table stays
    test_rows = [dict(r, split="test") for r in rows]
    assert "Split: **test** (seed = scenario seed + 1000000 + attempt" in format_tables(
        test_rows)
    mixed = rows + [dict(test_rows[0])]
    with pytest.raises(ValueError, match="mix the splits dev, test"):
        format_tables(mixed)
    with pytest.raises(ValueError, match="mix the splits"):
        st.paired_difference(mixed, method="fast", reference="best", metric="success")
    # From a results.csv: mixed rows are refused unless one split is chosen.
    records = [dict(r, split=s, wall_time_s=1.0, metrics=None)
               for r, s in ((rows[0], "dev"), (rows[1], "dev"), (rows[0], "test"))]
    path = tmp_path / "results.csv"
    write_results_csv(path, [dict(record_to_row(rec), success=True, duration_s=5.0,
                                   position_error_mm=2.0, overshoot_oscillation=0)
                              for rec in records])
    assert tables_main([str(path)]) == 2
    assert "mix the splits" in capsys.readouterr().err
    assert tables_main([str(path), "--split", "test"]) == 0
    out = capsys.readouterr().out
    assert "Split: **test**" in out and "| best | other | 1 | 1 |" in out


def test_headline_table_gives_sr_with_a_clustered_interval_and_the_essentials():
    from dct_drake.sweep.tables import format_headline_table

    # m: every trial of s0 and s1 succeeds, none of s2 or s3 (SR 50 %; resampling scenarios,
    # the interval spans nearly all of [0, 100]); r: every trial, 2 exits each.
    rows = []
    for i, scenario in enumerate(("s0", "s1", "s2", "s3")):
        for attempt in range(5):
            rows.append(_row("m", scenario, attempt, success=i < 2, duration_s=4.0, pe=1.0,
                             exits=1))
            rows.append(_row("r", scenario, attempt, duration_s=6.0, pe=3.0, exits=2))
    lines = format_headline_table(rows, n_boot=2000)
    (m,) = [line for line in lines if line.startswith("| m |")]
    (r,) = [line for line in lines if line.startswith("| r |")]
    low, high = (int(x) for x in m.split("|")[2].split("[")[1].rstrip("] ").split(","))
    assert m.split("|")[2].strip().startswith("50 [")
    assert low <= 10 and high >= 90  # 4 scenarios: all-or-nothing clusters
    assert "| 4.0 ± 0.0 | 1.0 ± 0.0 |" in m and "| 1.00 |" in m
    assert r.split("|")[2].strip() == "100 [100, 100]" and "| 2.00 |" in r
    assert "20 trials per method" in lines[-1]
