"""The intervals are right: on synthetic draws of known mean, the 95 % interval holds the truth in 93-97 % of 2,000
repetitions at 32 and 64 draws (normal and skewed); a ratio on the same draws is narrower paired than unpaired
when the draws are positively correlated; the number of draws a width needs; an evaluation's summary carries
them. Every draw seeded."""

from __future__ import annotations

import numpy as np
import pytest

from ristool import api
from ristool.intervals import Interval, mean_coverage, mean_interval, ratio_interval

SKEWED_SHAPE = 4.0  # gamma of shape 4: skewness 1, about a sum rate's over draws at one distance


@pytest.mark.parametrize("draws", [32, 64])
@pytest.mark.parametrize("law", ["normal", "skewed"])
def test_the_95_percent_interval_of_a_mean_holds_the_truth_in_93_to_97_percent_of_repetitions(draws, law):
    rng = np.random.default_rng(draws + (law == "skewed"))
    hits = 0
    for _ in range(2_000):
        x = rng.normal(1.0, 0.3, draws) if law == "normal" else rng.gamma(SKEWED_SHAPE, 1 / SKEWED_SHAPE, draws)
        hits += mean_interval(x).contains(1.0)
    assert 0.93 <= hits / 2_000 <= 0.97, hits / 2_000


def test_the_coverage_stated_beside_a_small_sample_is_measured_and_t_beats_the_bootstrap_at_8_draws():
    """At 8 draws the t interval keeps about 0.95 on normal draws and 0.94 on the skewed ones (what the report
    states beside a row of fewer than 32), where the percentile bootstrap of the same draws keeps under 0.92."""
    from scipy import stats

    coverage = mean_coverage(8, np.random.default_rng(8))
    assert 0.93 <= coverage["normal"] <= 0.97 and 0.92 <= coverage["skewed"] <= 0.97, coverage
    rng = np.random.default_rng(9)
    hits = 0
    for _ in range(300):
        x = rng.normal(1.0, 0.3, 8)
        ci = stats.bootstrap((x,), np.mean, n_resamples=999, method="percentile", random_state=rng).confidence_interval
        hits += ci.low <= 1.0 <= ci.high
    assert hits / 300 < 0.92


def test_a_paired_ratio_is_narrower_than_an_unpaired_one_on_positively_correlated_draws():
    rng = np.random.default_rng(3)
    common = rng.gamma(4.0, 0.25, 32)  # the channel's own spread, shared by both methods on a draw
    a, b = common * 0.95 + rng.normal(0, 0.01, 32), common + rng.normal(0, 0.01, 32)
    paired = ratio_interval(a, b, np.random.default_rng(0), resamples=1_999)
    unpaired = ratio_interval(a, b, np.random.default_rng(0), resamples=1_999, paired=False)
    assert paired.contains(float(a.mean() / b.mean())) and unpaired.contains(float(a.mean() / b.mean()))
    assert paired.half_width < 0.25 * unpaired.half_width, (paired, unpaired)


def test_a_paired_ratio_interval_holds_the_true_ratio():
    """200 repetitions of 32 paired draws whose true ratio is 0.9: the paired BCa interval holds it in 0.90-0.99."""
    rng = np.random.default_rng(4)
    hits = 0
    for _ in range(200):
        common = rng.gamma(4.0, 0.25, 32)
        a, b = 0.9 * common * rng.lognormal(0, 0.05, 32), common
        # the true ratio of the means: E[a] / E[b] = 0.9 E[lognormal] = 0.9 exp(0.05^2 / 2)
        hits += ratio_interval(a, b, rng, resamples=999).contains(0.9 * np.exp(0.05**2 / 2))
    assert 0.90 <= hits / 200 <= 0.99, hits / 200


def test_the_draws_a_width_needs_grow_as_the_square_of_the_half_width():
    interval = Interval(0.9, 1.1, 0.95, 16, "t")
    assert interval.draws_for(0.05) == 64 and interval.draws_for(0.2) == 16
    assert np.isnan(mean_interval(np.array([1.0])).low)


def test_an_evaluation_summary_carries_its_intervals_seeded(tmp_path):
    keys = ["method=es", "system=fig3", "antennas=4", "users=2", "elements=8", "profile.realizations=6"]
    runs = [api.evaluate(*keys, "method.evaluations=120", output_dir=str(tmp_path / str(i))) for i in range(2)]
    summary = runs[0].summary
    assert summary["sum_rate_ci_low"] < summary["sum_rate_bps_hz"] < summary["sum_rate_ci_high"]
    assert summary["sum_rate_over_reference_ci_low"] <= summary["sum_rate_over_reference"]
    assert summary["sum_rate_over_reference"] <= summary["sum_rate_over_reference_ci_high"]
    assert runs[1].summary["sum_rate_over_reference_ci_low"] == summary["sum_rate_over_reference_ci_low"]


def test_holds_is_decided_by_the_interval_and_a_straddling_one_is_undecided():
    from ristool.intervals import verdict

    assert verdict(Interval(1.01, 1.05, 0.95, 8, "t"), 1.0, 1.1) == "yes"
    assert verdict(Interval(0.90, 0.97, 0.95, 8, "t"), 1.0, 1.1) == "no"
    assert verdict(Interval(0.98, 1.03, 0.95, 8, "t"), 1.0, 1.1) == "undecided"
    assert verdict(Interval(float("nan"), float("nan"), 0.95, 1, "t"), 1.0, 1.1) == "undecided"


def test_the_ao_claim_reads_undecided_where_its_interval_straddles_the_band():
    """AO over a learner at one hop on 8 paired draws a distance: clearly in [1, 1.1] at every distance gives yes;
    one distance whose draws scatter around 1 (the mean just above 1, the interval across it) gives undecided,
    where the point ratios alone would have said yes."""
    import pandas as pd

    from ristool.claims import ao_claims

    rng = np.random.default_rng(5)
    rows = []
    for distance, (factor, scatter) in {4.0: (1.05, 0.002), 8.0: (1.004, 0.05)}.items():
        base = rng.gamma(4.0, 0.25e9, 8)
        for r, value in enumerate(base):
            rows.append({"method": "es", "hop": 1, "distance_m": distance, "realization": r, "throughput_bps": value})
            ao = value * (factor + scatter * rng.standard_normal())
            rows.append({"method": "ao", "hop": 1, "distance_m": distance, "realization": r, "throughput_bps": ao})
    table = pd.DataFrame(rows)
    one_hop = next(row for row in ao_claims(table) if row["claim"] == "AO / es, one hop")
    clear = next(row for row in ao_claims(table[table.distance_m == 4.0]) if row["claim"] == "AO / es, one hop")
    assert clear["holds"] == "yes" and one_hop["holds"] == "undecided", (clear, one_hop)
    assert "95% paired intervals" in one_hop["how"]
    needed, now = int(one_hop["draws for ±2 %"].split()[0]), clear["draws for ±2 %"]
    assert needed > 8 and now.endswith("from 8)"), (one_hop, clear)  # the scattered distance needs more than 8


def test_a_ratio_of_few_paired_draws_takes_the_interval_that_covers_there():
    """At 8 paired draws of a true ratio 0.9 (b gamma(4), a = 0.9 b u, u lognormal of spread 0.1), 1,000
    repetitions: the interval `ratio_interval` gives (the ratio estimator's t interval below 32 draws) holds the
    truth in 0.92-0.97 of them, where the paired BCa bootstrap of the same draws holds it in under 0.91."""
    from ristool.intervals import FEW, statistic_interval

    rng = np.random.default_rng(11)
    chosen = bootstrapped = 0
    repetitions = 1_000
    for i in range(repetitions):
        b = rng.gamma(4.0, 0.25, 8)
        a = 0.9 * b * rng.lognormal(-0.005, 0.1, 8)
        interval = ratio_interval(a, b, rng)
        assert interval.method == "ratio t" and 8 < FEW
        chosen += interval.contains(0.9)
        if i < 300:  # the bootstrap is the slow one: 300 of the repetitions
            bca = statistic_interval((a, b), lambda x, y, axis=-1: x.mean(axis) / y.mean(axis), rng, resamples=999)
            bootstrapped += bca.contains(0.9)
    assert 0.92 <= chosen / repetitions <= 0.97, chosen / repetitions
    assert bootstrapped / 300 < 0.91, bootstrapped / 300


def test_welch_difference_interval_holds_the_true_difference_of_two_small_samples():
    """Two independent samples of 3 and 4 draws (a learner's seeds at two powers), true difference 0.5: the
    Welch interval holds it in 0.93-0.98 of 2,000 repetitions; a difference wholly above 0 reads yes."""
    from ristool.intervals import difference_interval, verdict

    rng = np.random.default_rng(12)
    hits = sum(
        difference_interval(rng.normal(1.5, 0.2, 3), rng.normal(1.0, 0.4, 4)).contains(0.5) for _ in range(2_000)
    )
    assert 0.93 <= hits / 2_000 <= 0.98, hits / 2_000
    clear = difference_interval(np.array([2.0, 2.1, 2.05]), np.array([1.0, 1.1, 1.05]))
    assert verdict(clear, low=0.0) == "yes"
    assert verdict(difference_interval(np.array([1.0, 2.0, 3.0]), np.array([1.5, 2.5, 1.0])), low=0.0) == "undecided"


def test_the_hop_claim_holds_only_where_the_intervals_put_two_hops_ahead():
    """Two hops 1.3x one hop at every distance: with a tight spread over 32 draws the claim holds; with the
    same means and a spread so wide that every distance's interval straddles 1, it is undecided."""
    import pandas as pd

    from ristool.claims import hop_claims

    def table(scatter: float) -> pd.DataFrame:
        rng = np.random.default_rng(13)
        rows = []
        for distance in (2.0, 6.0, 10.0, 14.0, 18.0):
            for hop, factor in ((1, 1.0), (2, 1.3)):
                values = factor * 1e9 * np.exp(rng.normal(0.0, scatter, 32))
                rows += [
                    {"method": "manifold", "hop": hop, "distance_m": distance, "realization": r, "throughput_bps": v}
                    for r, v in enumerate(values)
                ]
        return pd.DataFrame(rows)

    def best(scatter: float) -> dict[str, str]:
        return next(r for r in hop_claims(table(scatter)) if r["claim"].startswith("two hops best"))

    assert best(0.01)["holds"] == "yes"
    assert best(2.0)["holds"] == "undecided", best(2.0)


def test_a_rates_interval_is_the_t_interval_above_zero_with_the_same_coverage():
    from ristool.intervals import MIN_DRAWS, nonnegative_interval

    rng = np.random.default_rng(11)
    truth, same, clipped_low = 0.05, 0, 0
    for _ in range(400):  # rates near 0 and skewed, where the t interval reaches below 0
        x = rng.exponential(truth, 5)
        t, rate = mean_interval(x), nonnegative_interval(x)
        assert rate.low >= 0 and rate.high == t.high and rate.low == max(t.low, 0.0)
        same += t.contains(truth) == rate.contains(truth)
        clipped_low += t.low < 0
    assert same == 400 and clipped_low > 50  # clipped often, and never once did it change a verdict on the mean
    assert np.isnan(nonnegative_interval(np.array([1.0, 2.0, 3.0])).low) and MIN_DRAWS == 4
    assert nonnegative_interval(np.array([1.0, 2.0, 3.0, 4.0])).contains(2.5)


def test_a_summary_of_few_draws_prints_no_interval_and_says_why(tmp_path):
    from typer.testing import CliRunner

    from ristool.cli import app

    tiny = ["antennas=4", "users=2", "elements=8", "hop=1"]
    few = CliRunner().invoke(app, ["evaluate", *tiny, "profile.realizations=2", f"output_dir={tmp_path / 'a'}"])
    assert few.exit_code == 0 and "ci_low" not in few.output and "none from 2 draws" in few.output, few.output
    enough = api.evaluate(*tiny, "profile.realizations=4", "pt=1e-3", output_dir=str(tmp_path / "b")).summary
    assert 0 <= enough["sum_rate_ci_low"] <= enough["sum_rate_bps_hz"] <= enough["sum_rate_ci_high"]
    assert "intervals" not in enough
