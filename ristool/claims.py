"""The paper's claims against what ristool measured, one row a claim and scheme, from the tables the sweeps write
(REPRODUCTION.md, "The paper's claims against what ristool measured"; `ristool report` writes it as claims.md and
claims.csv). Pure: tables in, a table out; the job (`jobs/report.py`) reads and writes the files.

Inputs, each None where its folder holds no table (its claims then read "not measured"):
- `fig2`: the rows of the Fig. 2 sweeps (`throughput.COLUMNS`: method, hop, distance_m (m), throughput_bps
  (bit/s), one row per channel draw; `realization` and `seed`, where present, pair the draws of two methods);
- `fig3`: the rows of the Fig. 3 training sweeps (`rewards.COLUMNS`, with method, reference_bps_hz (bit/s/Hz) and
  evaluations where present), one row per step;
- `sensitivity`: the rows of `make sensitivity` (`sensitivity.COLUMNS` and the swept knobs' columns);
- `size_rows`: the rows of `make size` (`size.COLUMNS`, with `channel.wavefront`), for claim 7.

Output (`claims`): the columns of `CLAIM_COLUMNS`: `#` (the claim's number in REPRODUCTION.md), `claim`, `paper`
(the paper's number or statement), `measured`, `how` (how `measured` was computed, with the interval's level and
draws where it has one), `holds` (yes, no, undecided where the interval straddles the claim's band or a censored
reach leaves it open, n/a where the paper gives nothing to hold against, or not measured), `draws for ±2 %`
(where a row has an interval: the draws that would bring it to 2 % of its mean, `needed_text`) and `coverage`
(where that interval stands on fewer than `intervals.FEW` draws: how often an interval of its kind from so few
holds the truth, measured on synthetic normal / skewed draws, `coverage_text`).

The numbers:
1. The 1 Gbit/s reach of each scheme's mean curve (`throughput.reach_table`, as in Fig. 2), and per method with
   two hops: reach(two hops) / reach(ZF) and reach(two hops) / reach(one hop), held against the paper's 1.5 and
   1.14 within `sensitivity.TOLERANCE`; from the sensitivity sweeps, the settings where both ratios are so near.
2. AO against each learner: per distance, the mean sum rate of AO (one hop) over the learner's (one hop, and two
   hops) on the draws both ran (`paired_ratio`).
3. Two hops against one hop: the share of the distances in 1-20 m where two hops' mean throughput is at least one
   hop's, and the ratio two / one at the nearest and farthest distance.
4. The final reward (mean over the last 10 % of steps, `rewards.reference_table`) at each transmit power.
5. Steps (and reward evaluations) until the running average reward reaches 90 % of its final value
   (`rewards.steps_to_settle`), at the lowest against the highest power; not written for a learner whose start is
   already there at every power (a policy deciding in one pass, the hybrid from its closed form): it has no
   learning curve to settle.
6. Each learner as a fraction of manifold: Fig. 2, the mean over distances of `paired_ratio(learner, manifold)`
   per hop; Fig. 3, the final reward over the `reference_bps_hz` column's mean.
7. The paper's plane-wave links against spherical waves on the same draws (beyond the paper): per scheme, the
   spherical over the plane reach and throughput at 10 m and 20 m over the swept surface sizes
   (`size.spherical_over_plane`); the plane-wave reading holds where every ratio is within `sensitivity.TOLERANCE`.
8. Users who move (beyond the paper): per setting and method, the share of its static rate it keeps at
   `motion.WALKING_M_S` and the speed at which it falls below ZF without RIS (`motion.motion_table`); and
   whether the best method at walking speed keeps `KEPT_TARGET` of the static optimum (manifold's static rate on
   the same draws). Per channel model (`tracking_claims`, from the trackers' table of `make motion`): the best
   tracker, each update after its own measured latency, against `benchmarks.MOTION_TARGETS` at walking speed and
   where a target is set at another speed.
9. Fig. 2 in a ray-traced scene (beyond the paper, `scene_claims`): claims 1, 3 and 6 read on the scene's rows of
   `make raytrace`, and whether the scene orders ZF, one hop and two hops as the stochastic model does on the
   same placements, at 10 m and 20 m.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable

import numpy as np
import pandas as pd

from ristool import benchmarks, intervals
from ristool.config.schema import LEARNERS, METHODS
from ristool.figures import motion, raytrace, rewards, sensitivity, size, throughput

CLAIM_COLUMNS = ("#", "claim", "paper", "measured", "how", "holds", "draws for ±2 %", "coverage")
WIDTH = 0.02  # the half-width, as a share of the mean, that the last column's draw count would bring an interval to
NOT_MEASURED = "not measured"
A_LITTLE = 1.10  # "AO a little better than the single-hop learner": AO / learner within [1, A_LITTLE]
NEARLY_ALL = 0.9  # "two hops best over nearly all of 1-20 m": a share of the distances of at least this
PAPER_DISTANCES_M = (1.0, 20.0)  # the paper's distance axis (m)
SCENE_CLAIM = 9  # the claim read on a ray-traced scene (`scene_claims`)
TRACKER_CLAIM = "best tracker's share of the static optimum, each update after its measured latency"  # claim 8
KEPT_TARGET = 0.90  # claim 8: the best method keeps this share of the static optimum at walking speed
WITHIN = f"±{100 * sensitivity.TOLERANCE:g} %"  # the tolerance as the table's how column writes it: ±10 %

Row = dict[str, str]


def _row(
    number: int, claim: str, paper: str, measured: str, how: str, holds: str, needed: str = "", coverage: str = ""
) -> Row:
    values = (str(number), claim, paper, measured, how, holds, needed, coverage)
    return dict(zip(CLAIM_COLUMNS, values, strict=True))


COVERAGE_OF = {"t": "t", "Welch t": "t", "ratio t": "ratio", "paired bootstrap, BCa": "ratio"}
"""The measured coverage (`intervals.coverage`) that stands for an interval of each method; any other bootstrap
is read as the percentile bootstrap's."""


def coverage_text(interval: intervals.Interval) -> str:
    """For an interval from fewer than `intervals.FEW` draws: the measured share of synthetic samples of as many
    draws whose interval of its method holds the truth, normal / skewed ("" from more draws, or none)."""
    if not 2 <= interval.draws < intervals.FEW:
        return ""
    method = COVERAGE_OF.get(interval.method, "percentile")
    normal, skewed = intervals.coverage(method, interval.draws)
    return f"{normal:.2f} / {skewed:.2f} at {interval.draws} draws ({interval.method})"


def needed_text(interval: intervals.Interval, mean: float) -> str:
    """The draws that would bring `interval` to +-WIDTH of `mean` (as 1 / sqrt(n) shrinks it), beside its
    half-width now: "n (now +-h %, from d draws)"."""
    if not (math.isfinite(interval.half_width) and mean > 0):
        return ""
    share = interval.half_width / mean
    return f"{interval.draws_for(WIDTH * mean)} (now ±{100 * share:.1f} %, from {interval.draws})"


def _absent(number: int, claim: str, paper: str, what: str) -> Row:
    return _row(number, claim, paper, NOT_MEASURED, f"no {what}", NOT_MEASURED)


def number(value: float) -> str:
    """A measured number for the table: n/a for NaN, no decimals from 100 up, one from 10, two from 1, else three."""
    if not math.isfinite(value):
        return "n/a"
    digits = next((digits for bound, digits in ((100, 0), (10, 1), (1, 2)) if abs(value) >= bound), 3)
    return f"{value:.{digits}f}"


def _in_order(methods: pd.Series) -> list[str]:
    """The distinct methods of `methods` in the method table's order (the figures' order), others after."""
    order = {name: i for i, name in enumerate(METHODS)}
    return sorted(dict.fromkeys(methods), key=lambda name: (order.get(name, len(order)), name))


def _yes(condition: bool) -> str:
    return "yes" if condition else "no"


def _span(values: pd.Series, unit: str = "m") -> str:
    """'lo-hi over d0-d1 m (n distances)' of a series indexed by distance (m)."""
    lo, hi = number(float(values.min())), number(float(values.max()))
    where = f"{values.index.min():g}-{values.index.max():g} {unit}"
    return f"{lo if lo == hi else f'{lo}-{hi}'} over {where} ({len(values)} distances)"


def _per_power(values: Iterable[float], powers: Iterable[float]) -> str:
    """'a / b / c at 5 / 20 / 30 W'."""
    return f"{' / '.join(number(v) for v in values)} at {' / '.join(f'{p:g}' for p in powers)} W"


# --- claim 1: the 1 Gbit/s ranges and their ratios ---------------------------------------------------------------


def reach_text(reach: float, censored: bool) -> str:
    """A reach (m) as the table gives it: '> d m' where the curve never falls below 1 Gbit/s on the grid."""
    if not math.isfinite(reach):
        return "below 1 Gbit/s at the nearest distance"
    return f"> {reach:.1f} m" if censored else f"{reach:.1f} m"


def reach_span_text(low: float, high: float, high_censored: bool) -> str:
    """'[low, high] m' of a reach's interval ('[low, > high] m' where its top runs beyond the grid)."""
    if not (math.isfinite(low) and math.isfinite(high)):
        return ""
    return f"[{low:.1f}, {'> ' if high_censored else ''}{high:.1f}] m"


def reach_ratio_interval(
    top: tuple[np.ndarray, np.ndarray], bottom: tuple[np.ndarray, np.ndarray], paper: float
) -> tuple[str, str]:
    """(the interval's text, holds) of reach(top) / reach(bottom) from their resampled reaches (each ([B] reaches,
    [B] censored), `throughput.resampled_reaches`) against `paper` within `sensitivity.TOLERANCE`: holds where the
    percentile interval lies within the band, no where it lies wholly outside, undecided where it straddles. A
    ratio whose numerator was censored in more than the tail's share of resamples is only a lower bound there
    (decides no only above the band), a censored denominator only an upper bound."""
    tail = (1 - intervals.LEVEL) / 2
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = top[0] / bottom[0]
    if not np.isfinite(ratio).any():
        return "n/a", "undecided"
    low, high = (float(v) for v in np.nanquantile(ratio, [tail, 1 - tail]))
    band = paper * (1 - sensitivity.TOLERANCE), paper * (1 + sensitivity.TOLERANCE)
    text = f"[{low:.2f}, {high:.2f}]"
    found = intervals.verdict(intervals.Interval(low, high, intervals.LEVEL, len(ratio), "bootstrap"), *band)
    if top[1].mean() > tail:
        return f"[> {low:.2f}, ...]", "no" if low > band[1] else "undecided"
    if bottom[1].mean() > tail:
        return f"[..., < {high:.2f}]", "no" if high < band[0] else "undecided"
    return text, found


def reach_ratio(numerator: tuple[float, bool], denominator: tuple[float, bool], paper: float) -> tuple[str, str]:
    """(measured, holds) of reach(numerator) / reach(denominator), each (reach in m, censored), against `paper`
    within `sensitivity.TOLERANCE`. A censored numerator makes the ratio a lower bound ('> r'), a censored
    denominator an upper bound ('< r'); a bound decides only when it lies outside the tolerance."""
    (top, top_censored), (bottom, bottom_censored) = numerator, denominator
    ratio = top / bottom if bottom > 0 else math.nan
    low, high = paper * (1 - sensitivity.TOLERANCE), paper * (1 + sensitivity.TOLERANCE)
    if not math.isfinite(ratio) or (top_censored and bottom_censored):
        return "n/a", "undecided"
    if top_censored:
        return f"> {ratio:.2f}", "no" if ratio > high else "undecided"
    if bottom_censored:
        return f"< {ratio:.2f}", "no" if ratio < low else "undecided"
    return f"{ratio:.2f}", _yes(low <= ratio <= high)


def range_claims(fig2: pd.DataFrame | None) -> list[Row]:
    """Claim 1 from Fig. 2: each scheme's 1 Gbit/s reach, and per method with two hops its two ratios."""
    paper_zf, paper_one = sensitivity.PAPER["two_hop_over_zf"], sensitivity.PAPER["two_hop_over_one_hop"]
    paper = f"two hops: about {paper_zf:g}x ZF's reach and {paper_one:g}x one hop's"
    if fig2 is None:
        return [_absent(1, "1 Gbit/s reach and its ratios", paper, "Fig. 2 table")]
    how = (
        f"the mean curve's first fall below 1 Gbit/s, log-linear; >: beyond the grid; {intervals.LEVEL:.0%} "
        "interval: every distance's draws resampled at once"
    )
    resampled = throughput.scheme_resamples(fig2)
    reach = throughput.reach_table(fig2, resampled)
    rows = []
    for r in reach.itertuples():
        draws = int(r.draws_per_point)
        span = reach_span_text(r.reach_ci_low_m, r.reach_ci_high_m, bool(r.reach_ci_high_censored))
        percentile = intervals.Interval(r.reach_ci_low_m, r.reach_ci_high_m, intervals.LEVEL, draws, "percentile")
        measured = f"{reach_text(r.reach_1gbps_m, r.censored)} {span}".strip()
        rows.append(
            _row(1, f"1 Gbit/s reach, {r.scheme}", "not stated", measured, how, "n/a", "", coverage_text(percentile))
        )
    found = {(r.method, r.hop): (float(r.reach_1gbps_m), bool(r.censored)) for r in reach.itertuples()}
    zf_key = next((key for key in found if key[0] == "zf"), None)
    for method in dict.fromkeys(reach["method"]):
        if (method, 2) not in found:
            continue
        for name, base, target in (("ZF", zf_key, paper_zf), (f"{method}, one hop", (method, 1), paper_one)):
            claim = f"reach of {method}, two hops / {name}"
            if base is None or base not in found:
                rows.append(_absent(1, claim, f"about {target:g}", f"{name} rows in the Fig. 2 table"))
                continue
            point, _ = reach_ratio(found[(method, 2)], found[base], target)
            span, holds = reach_ratio_interval(resampled[(method, 2)], resampled[base], target)
            how_ratio = (
                f"ratio of the reaches, its {intervals.LEVEL:.0%} interval from every distance's draws resampled "
                f"at once; holds: the interval within {WITHIN} (>, <: a bound)"
            )
            draws = int(reach.set_index(["method", "hop"]).loc[[(method, 2), base], "draws_per_point"].min())
            coverage = coverage_text(intervals.Interval(0.0, 0.0, intervals.LEVEL, draws, "percentile"))
            rows.append(_row(1, claim, f"about {target:g}", f"{point} {span}", how_ratio, holds, "", coverage))
    return rows


def regime_claims(table: pd.DataFrame | None) -> list[Row]:
    """Claims 1 and 3 in the sensitivity sweeps: the settings where both range ratios are near the paper's, and
    there the share of 1-20 m where two hops beat one."""
    paper = f"{sensitivity.PAPER['two_hop_over_zf']:g} and {sensitivity.PAPER['two_hop_over_one_hop']:g}"
    claim = "a setting of the open knobs with both range ratios near the paper's"
    claim_3 = "two hops best over nearly all of 1-20 m, where the ratios are the paper's"
    if table is None:
        return [_absent(1, claim, paper, "sensitivity table"), _absent(3, claim_3, "nearly all", "sensitivity table")]
    numbers = sensitivity.reach_by_knob(table)
    if numbers.empty:
        what = "swept knob in the sensitivity table"
        return [_absent(1, claim, paper, what), _absent(3, claim_3, "nearly all", what)]

    def setting(r: pd.Series) -> str:
        return f"{r['knob']}={r['value']}: {number(r['two_hop_over_zf'])}, {number(r['two_hop_over_one_hop'])}"

    regime = numbers[numbers["paper_regime"].astype(bool)]
    how = f"manifold's reaches per knob value; both within {WITHIN}, none beyond the grid"
    if regime.empty:
        deviations = [(numbers[key] / target - 1).abs() for key, target in sensitivity.PAPER.items()]
        off = pd.concat(deviations, axis=1).max(axis=1)
        closest = numbers.loc[off.idxmin()] if off.notna().any() else None
        measured = f"none of {len(numbers)}" + (f"; nearest {setting(closest)}" if closest is not None else "")
        return [
            _row(1, claim, paper, measured, how, "no"),
            _row(3, claim_3, "nearly all", "n/a", "no such setting", "n/a"),
        ]
    rows = [_row(1, claim, paper, "; ".join(setting(r) for _, r in regime.iterrows()), how, "yes")]
    if "two_hop_best_share_1_20m" in regime:
        for _, r in regime.iterrows():
            share = float(r["two_hop_best_share_1_20m"])
            measured = f"{number(share)} at {r['knob']}={r['value']}"
            how_3 = "share of the distances in 1-20 m with two hops' mean ≥ one hop's (manifold)"
            rows.append(_row(3, claim_3, "nearly all", measured, how_3, _yes(share >= NEARLY_ALL)))
    return rows


def wavefront_claims(size_rows: pd.DataFrame | None) -> list[Row]:
    """Claim 7: per scheme, how far the plane-wave figure is from the spherical one over the surface sizes."""
    claim = "plane-wave links (the paper's reading) against spherical waves, same draws"
    paper = "plane waves (array responses)"
    if size_rows is None:
        return [_absent(7, claim, paper, "size table")]
    sizes = size.size_table(size_rows)
    ratios = size.spherical_over_plane(sizes)
    if ratios.empty:
        return [_absent(7, claim, paper, "plane and spherical rows in the size table")]
    ratios = ratios.merge(size.ratio_intervals(size_rows), on=list(size.KEYS), how="left")
    columns = {"reach": "reach_ratio", **{f"{d:g} m": f"at_{d:g}m_ratio" for d in size.AT_M}}
    how = (
        f"spherical / plane per N (reach, throughput at 10 and 20 m), {intervals.LEVEL:.0%} intervals on the same "
        f"draws; holds: every ratio's interval within {WITHIN}, no: one wholly outside"
    )
    band = 1 - sensitivity.TOLERANCE, 1 + sensitivity.TOLERANCE
    rows = []
    for scheme, group in ratios.groupby("scheme", sort=False):
        group = group.set_index("elements").sort_index()
        spans = []
        verdicts = []
        for name, column in columns.items():
            known = group[group[column].notna()]
            if known.empty:
                continue
            for r in known.itertuples():
                low, high = getattr(r, f"{column}_ci_low"), getattr(r, f"{column}_ci_high")
                verdicts.append(
                    intervals.verdict(intervals.Interval(low, high, intervals.LEVEL, 0, "bootstrap"), *band)
                )
            lo, hi = number(float(known[column].min())), number(float(known[column].max()))
            low, high = number(float(known[f"{column}_ci_low"].min())), number(float(known[f"{column}_ci_high"].max()))
            spans.append(f"{name} {lo if lo == hi else f'{lo}-{hi}'} [{low}, {high}]")
        if group["reach_ratio"].isna().all():
            spans.insert(0, "reach beyond the grid")
        where = f"N = {group.index.min():,}-{group.index.max():,}"
        measured = f"{'; '.join(spans)} over {where}"
        draws = int(sizes[sizes["scheme"] == scheme]["draws_per_point"].min())
        coverage = coverage_text(intervals.Interval(0.0, 0.0, intervals.LEVEL, draws, "ratio t"))
        holds = combined_verdict(verdicts) if verdicts else "undecided"
        rows.append(_row(7, f"{claim}, {scheme}", paper, measured, how, holds, "", coverage))
    return rows


def zf_crossing_text(method: str, below_m_s: float) -> str:
    """Where `method` falls below ZF, as claim 8 says it."""
    if method == motion.NO_RIS:
        return "what the crossing is measured against"
    if not math.isfinite(below_m_s):
        return "never below ZF up to the fastest speed swept"
    if below_m_s == 0:
        return "below ZF even standing still"
    return f"below ZF from {number(below_m_s)} m/s"


def motion_claims(motion_rows: pd.DataFrame | None) -> list[Row]:
    """Claim 8: per setting, each method's share of its static rate at walking speed and the speed where it falls
    below ZF; the best method at walking speed against the static optimum."""
    claim = f"users walking at {motion.WALKING_M_S:g} m/s, each decision after its latency"
    paper = "not studied (every decision scored on its own channel)"
    if motion_rows is None:
        return [_absent(8, claim, paper, "motion table")]
    numbers = motion.motion_table(motion_rows)
    walking = numbers[np.isclose(numbers["speed_m_s"], motion.WALKING_M_S) & ~numbers["warm_start"]]
    if walking.empty:
        return [_absent(8, claim, paper, f"rows at speed_m_s={motion.WALKING_M_S:g} in the motion table")]
    rows = []
    how = (
        "mean rate at the speed / the same method's static rate, same draws, its "
        f"{intervals.LEVEL:.0%} interval; ZF crossing interpolated in log speed"
    )

    def span(r: pd.Series, name: str) -> intervals.Interval:
        draws = int(r["draws"])
        return intervals.Interval(
            r[f"{name}_ci_low"], r[f"{name}_ci_high"], intervals.LEVEL, draws, intervals.ratio_method(draws)
        )

    for setting, part in walking.groupby(list(motion.SETTING), dropna=False, sort=False):
        where = motion.setting_label(*setting)
        for method in _in_order(part["method"]):
            r = part[part["method"] == method].iloc[0]
            crossing = zf_crossing_text(method, float(r["falls_below_zf_m_s"]))
            kept = span(r, "kept")
            measured = (
                f"keeps {number(float(r['kept']))} {interval_text(kept)} of its static rate "
                f"({r['latency_ms']:.3g} ms, {r['latency']}); {crossing}"
            )
            evidence = needed_text(kept, float(r["kept"])), coverage_text(kept)
            rows.append(_row(8, f"{claim}, {where}, {method}", paper, measured, how, "n/a", *evidence))
        if not part["of_optimum"].notna().any():
            continue
        best = part.loc[part["of_optimum"].idxmax()]
        share, of_optimum = float(best["of_optimum"]), span(best, "of_optimum")
        measured = (
            f"{best['method']}: {number(share)} {interval_text(of_optimum)} of the static optimum "
            f"({best['latency_ms']:.3g} ms, {best['latency']})"
        )
        target = f"best method keeps >= {KEPT_TARGET:g} of the static optimum at {motion.WALKING_M_S:g} m/s, {where}"
        how_best = f"rate / manifold's static rate on the same draws; holds: its interval at or above {KEPT_TARGET:g}"
        holds = intervals.verdict(of_optimum, low=KEPT_TARGET)
        evidence = needed_text(of_optimum, share), coverage_text(of_optimum)
        rows.append(_row(8, target, paper, measured, how_best, holds, *evidence))
    return rows


def tracking_claims(tracking: pd.DataFrame | None) -> list[Row]:
    """Claim 8 per channel model: at walking speed on every channel model of the trackers' table
    (`benchmarks.MOTION_TRACKING_COLUMNS`), and at every speed `benchmarks.MOTION_TARGETS` sets a target for, the
    tracker with the highest share of the static optimum (each update after its own measured latency), its
    interval, and whether it meets the target (n/a where none is set)."""
    claim = TRACKER_CLAIM
    paper = "not studied (every decision scored on its own channel)"
    if tracking is None:
        return [_absent(8, f"{claim}, per channel model", paper, "trackers' table (make motion)")]
    how = "rate / manifold's static rate on the same draws, its interval; holds: the interval at or above the target"
    rows = []
    for (channel, speed), part in tracking.groupby(["channel", "speed_m_s"], sort=False):
        target = benchmarks.MOTION_TARGETS.get((str(channel), float(speed)))
        if target is None and not np.isclose(speed, motion.WALKING_M_S):
            continue
        best = part.loc[part["of_optimum"].idxmax()]
        draws = int(best["draws"])
        span = intervals.Interval(
            float(best["of_optimum_ci_low"]),
            float(best["of_optimum_ci_high"]),
            intervals.LEVEL,
            draws,
            intervals.ratio_method(draws),
        )
        start = "warm" if bool(best["warm_start"]) else "cold"
        measured = (
            f"{best['tracker']} ({start}, {float(best['update_ms']):.3g} ms an update): "
            f"{number(float(best['of_optimum']))} {interval_text(span)}"
        )
        wanted = "no target set" if target is None else f">= {target:g}"
        holds = "n/a" if target is None else intervals.verdict(span, low=target)
        evidence = needed_text(span, float(best["of_optimum"])), coverage_text(span)
        rows.append(_row(8, f"{claim} ({wanted}), {channel}, {speed:g} m/s", paper, measured, how, holds, *evidence))
    return rows


# --- claim 9: Fig. 2 in a ray-traced scene ------------------------------------------------------------------------

ORDER_SCHEMES = (("zf", 0), ("manifold", 1), ("manifold", 2))  # Fig. 2's schemes whose ordering claim 9 reads
ORDER_DISTANCES_M = (10.0, 20.0)  # where claim 9 reads it


def scheme_order(table: pd.DataFrame, distance_m: float) -> dict[tuple[str, int], float]:
    """The mean throughput (bit/s) at `distance_m` of each of `ORDER_SCHEMES` that `table` holds there, highest
    first."""
    at = table[np.isclose(table["distance_m"], distance_m)]
    means = {s: float(_scheme(at, *s)["throughput_bps"].mean()) for s in ORDER_SCHEMES if _has(at, *s)}
    return dict(sorted(means.items(), key=lambda item: -item[1]))


def order_text(means: dict[tuple[str, int], float]) -> str:
    """'manifold, 2-hop 3.10 > ... (Gbit/s)': schemes by mean throughput."""
    return " > ".join(f"{throughput.scheme_label(*s)} {number(mean / 1e9)}" for s, mean in means.items()) + " Gbit/s"


def ordering_row(traced: pd.DataFrame, stochastic: pd.DataFrame, model: str, distance_m: float) -> Row:
    """Whether the scene orders Fig. 2's schemes at `distance_m` as the stochastic `model` does: each pair that is
    adjacent in the model's order, its ratio in the scene (unpaired: the hop counts are different channels) by
    its interval above 1 (yes), below (no)."""
    claim = f"Fig. 2's ordering of the schemes holds in the ray-traced scene, {distance_m:g} m"
    expected = scheme_order(stochastic, distance_m)
    found = scheme_order(traced, distance_m)
    names = {s: throughput.scheme_label(*s) for s in ORDER_SCHEMES}
    measured = f"scene: {order_text(found)}; {model}: {order_text(expected)}"
    verdicts = []
    at = traced[np.isclose(traced["distance_m"], distance_m)]
    for upper, lower in itertools.pairwise(expected):
        if not (_has(at, *upper) and _has(at, *lower)):
            continue
        a, b = (_scheme(at, *s)["throughput_bps"].to_numpy() for s in (upper, lower))
        span = intervals.ratio_interval(a, b, np.random.default_rng(0), paired=False)
        measured += f"; scene {names[upper]} / {names[lower]} {number(a.mean() / b.mean())} {interval_text(span)}"
        verdicts.append(intervals.verdict(span, low=1.0))
    how = (
        f"mean throughput at {distance_m:g} m per scheme; holds: in the scene, each pair adjacent in the stochastic "
        f"order has its ratio's {intervals.LEVEL:.0%} interval (unpaired bootstrap) above 1"
    )
    holds = combined_verdict(verdicts) if len(found) == len(expected) >= 2 else "undecided"
    return _row(
        9, claim, f"{' > '.join(names[s] for s in expected)} ({model}, the same placements)", measured, how, holds
    )


def scene_claims(scene: pd.DataFrame | None) -> list[Row]:
    """Claim 9 (beyond the paper): Fig. 2 in a ray-traced scene (`make raytrace`'s table, a `channel` column with
    `raytraced` beside a stochastic model on the same placements): claim 1's reaches and ratios, claim 3's two
    hops against one, each learner as a fraction of manifold (the policy trained on stochastic channels and the
    one trained in the scene apart, `figures.raytrace.variants`), each read on the scene's rows; and whether the
    scene orders the schemes as the stochastic model does (`ordering_row`)."""
    claim = "Fig. 2's ordering of the schemes holds in the ray-traced scene"
    if scene is None:
        return [_absent(SCENE_CLAIM, claim, "not studied", "ray-traced study's table (make raytrace)")]
    scene = raytrace.variants(scene)
    traced = scene[scene["channel"].astype(str) == raytrace.TRACED]
    others = [str(c) for c in dict.fromkeys(scene["channel"].astype(str)) if c != raytrace.TRACED]
    if traced.empty:
        return [_absent(SCENE_CLAIM, claim, "not studied", f"rows of channel={raytrace.TRACED} in the study's table")]
    rows = []
    for row in [*range_claims(traced), *hop_claims(traced)]:
        rows.append({**row, "#": str(SCENE_CLAIM), "claim": f"{row['claim']}, in the ray-traced scene"})
    for learner in _in_order(traced["method"]):
        for hop in (1, 2):
            if learner not in ("zf", "manifold") and _has(traced, learner, hop) and _has(traced, "manifold", hop):
                where = "one hop" if hop == 1 else "two hops"
                rows.append(
                    fraction_row(
                        SCENE_CLAIM, f"{learner} / manifold, {where}, in the ray-traced scene", traced, learner, hop
                    )
                )
    for model in others:
        stochastic = scene[scene["channel"].astype(str) == model]
        rows += [ordering_row(traced, stochastic, model, d) for d in ORDER_DISTANCES_M]
    return rows


# --- claims 2, 3 and 6: sum rates on the same draws ---------------------------------------------------------------


def _scheme(table: pd.DataFrame, method: str, hop: int) -> pd.DataFrame:
    rows = table[table["method"] == method]
    return rows if method == "zf" else rows[rows["hop"] == hop]


def paired_draws(table: pd.DataFrame, numerator: tuple[str, int], denominator: tuple[str, int]) -> pd.DataFrame:
    """The throughputs (`top`: scheme `numerator` = (method, hop), `bottom`: `denominator`) of the draws both
    ran, one row a draw, indexed by distance_m and, where the table has them, seed and realization (the draws
    paired by them; else each scheme's mean at the distance)."""
    keys = ["distance_m", *[column for column in ("seed", "realization") if column in table.columns]]
    top, bottom = (
        _scheme(table, *scheme).groupby(keys)["throughput_bps"].mean() for scheme in (numerator, denominator)
    )
    return pd.concat([top, bottom], axis=1, keys=["top", "bottom"], join="inner")


def paired_ratio(table: pd.DataFrame, numerator: tuple[str, int], denominator: tuple[str, int]) -> pd.Series:
    """Per distance_m (m, the index, ascending): the mean throughput of scheme `numerator` = (method, hop) over
    that of `denominator`, on the draws both ran (`paired_draws`); distances that either lacks are left out, NaN
    where the denominator is 0."""
    means = paired_draws(table, numerator, denominator).groupby(level="distance_m").mean().sort_index()
    return means["top"] / means["bottom"].where(means["bottom"] > 0)


def ratio_intervals(
    table: pd.DataFrame, numerator: tuple[str, int], denominator: tuple[str, int], paired: bool = True
) -> dict[float, intervals.Interval]:
    """Per distance_m: the interval of `paired_ratio` over the draws both ran (`intervals.ratio_interval` at
    `intervals.LEVEL`, resampled from a generator seeded 0, so the report is the same every run); paired=False:
    of the ratio of the two schemes' means on each one's own draws, for schemes that are not the same channels."""
    rng = np.random.default_rng(0)
    if not paired:
        top, bottom = (_scheme(table, *scheme) for scheme in (numerator, denominator))
        found = {}
        for d, part in top.groupby("distance_m"):
            under = bottom[bottom["distance_m"] == d]["throughput_bps"].to_numpy(float)
            if len(under):
                found[float(d)] = intervals.ratio_interval(
                    part["throughput_bps"].to_numpy(float), under, rng, paired=False
                )
        return found
    pairs = paired_draws(table, numerator, denominator)
    return {
        float(d): intervals.ratio_interval(part["top"].to_numpy(), part["bottom"].to_numpy(), rng)
        for d, part in pairs.groupby(level="distance_m")
    }


def combined_verdict(verdicts: Iterable[str]) -> str:
    """no where any part is no, yes where every part is yes, else undecided."""
    found = set(verdicts)
    return "no" if "no" in found else "yes" if found == {"yes"} else "undecided"


def interval_text(interval: intervals.Interval) -> str:
    """'[lo, hi]' of an interval, as the measured column writes it."""
    return f"[{number(interval.low)}, {number(interval.high)}]"


def _has(table: pd.DataFrame, method: str, hop: int) -> bool:
    return not _scheme(table, method, hop).empty


def ao_claims(fig2: pd.DataFrame | None) -> list[Row]:
    """Claim 2: AO (one hop) against each learner at one hop ("a little better") and at two hops ("much less")."""
    paper_one, paper_two = "AO a little better: just above 1", "AO much less: below 1"
    how = "per distance, AO / the learner, mean sum rates on the draws both ran"
    rows = []
    for learner in LEARNERS:
        claims_of = ((1, f"AO / {learner}, one hop", paper_one), (2, f"AO / {learner}, two hops", paper_two))
        for hop, claim, paper in claims_of:
            if fig2 is None or not _has(fig2, "ao", 1) or not _has(fig2, learner, hop):
                rows.append(_absent(2, claim, paper, f"ao and {learner} (hop {hop}) rows in the Fig. 2 table"))
                continue
            ratio = paired_ratio(fig2, ("ao", 1), (learner, hop)).dropna()
            if ratio.empty:
                rows.append(_absent(2, claim, paper, "distance that both ran"))
                continue
            spans = ratio_intervals(fig2, ("ao", 1), (learner, hop))
            draws = min(spans[d].draws for d in ratio.index)
            widest = max(ratio.index, key=lambda d: spans[d].half_width / max(float(ratio[d]), 1e-300))
            needed = needed_text(spans[widest], float(ratio[widest]))
            coverage = coverage_text(spans[widest])
            level = f"{intervals.LEVEL:.0%} paired intervals per distance, {draws}+ draws each"
            if hop == 1:
                holds = combined_verdict(intervals.verdict(spans[d], 1.0, A_LITTLE) for d in ratio.index)
                how_one = f"{how}; holds: every distance's interval in [1, {A_LITTLE:g}] ({level})"
                rows.append(_row(2, claim, paper, _span(ratio), how_one, holds, needed, coverage))
            else:
                below = int((ratio < 1).sum())
                measured = f"{_span(ratio)}; below 1 at {below} of {len(ratio)}"
                holds = combined_verdict(intervals.verdict(spans[d], high=1.0) for d in ratio.index)
                how_two = f"{how}; holds: every distance's interval below 1 ({level})"
                rows.append(_row(2, claim, paper, measured, how_two, holds, needed, coverage))
    return rows


def hop_claims(fig2: pd.DataFrame | None) -> list[Row]:
    """Claim 3 from Fig. 2, per method with both hops: the share of 1-20 m where two hops' mean throughput is at
    least one hop's, and whether the ratio two / one is larger at the farthest distance than at the nearest, each
    decided by the ratio's interval at every distance (`ratio_intervals`, unpaired: the two hop counts are
    different channels): two hops ahead at a distance where its interval lies at or above 1, behind where below."""
    best, grows = "two hops best over nearly all of 1-20 m", "the gap grows with distance"
    if fig2 is None:
        return [_absent(3, best, "nearly all", "Fig. 2 table"), _absent(3, grows, "grows", "Fig. 2 table")]
    rows = []
    low, high = PAPER_DISTANCES_M
    for method in _in_order(fig2["method"]):
        if not (_has(fig2, method, 1) and _has(fig2, method, 2)) or method == "zf":
            continue
        ratio = hop_ratio(fig2, method)
        ratio = ratio[(ratio.index >= low) & (ratio.index <= high)].dropna()
        if ratio.empty:
            continue
        spans = ratio_intervals(fig2, (method, 2), (method, 1), paired=False)
        spans = {d: spans[d] for d in ratio.index}
        ahead = ratio >= 1
        decided = sum(spans[d].low >= 1 for d in ratio.index)
        possible = sum(spans[d].high >= 1 for d in ratio.index)
        share = float(ahead.mean())
        behind = ratio.index[~ahead.to_numpy()]
        since = (
            f"; ahead from {ratio.index[ratio.index > behind.max()].min():g} m on"
            if len(behind) and ahead.iloc[-1]
            else ""
        )
        measured = f"{number(share)} ({int(ahead.sum())} of {len(ratio)} distances, {decided} by interval){since}"
        how = (
            "share of the distances in 1-20 m with two hops' mean ≥ one hop's; holds: at least "
            f"{NEARLY_ALL:g} of them with the ratio's {intervals.LEVEL:.0%} interval ≥ 1, no: fewer than that "
            "could be"
        )
        n = len(ratio)
        holds = "yes" if decided >= NEARLY_ALL * n else "no" if possible < NEARLY_ALL * n else "undecided"
        widest = max(ratio.index, key=lambda d: spans[d].half_width / max(float(ratio[d]), 1e-300))
        evidence = needed_text(spans[widest], float(ratio[widest])), coverage_text(spans[widest])
        rows.append(_row(3, f"{best}, {method}", "nearly all", measured, how, holds, *evidence))
        first, last = spans[ratio.index[0]], spans[ratio.index[-1]]
        measured = (
            f"{number(float(ratio.iloc[0]))} {interval_text(first)} at {ratio.index[0]:g} m, "
            f"{number(float(ratio.iloc[-1]))} {interval_text(last)} at {ratio.index[-1]:g} m"
        )
        how = "mean two hops / one hop; holds: the farthest distance's interval wholly above the nearest's"
        holds = "yes" if last.low > first.high else "no" if last.high < first.low else "undecided"
        rows.append(_row(3, f"{grows}, {method}", "grows", measured, how, holds, "", coverage_text(first)))
    return rows or [_absent(3, best, "nearly all", "method with both hops in the Fig. 2 table")]


def hop_ratio(fig2: pd.DataFrame, method: str) -> pd.Series:
    """Per distance_m (ascending): `method`'s mean throughput with two hops over its mean with one."""
    means = fig2[fig2["method"] == method].groupby(["hop", "distance_m"])["throughput_bps"].mean()
    both = means.unstack("hop").dropna()
    return (both[2] / both[1].where(both[1] > 0)).sort_index()


def fraction_row(claim_number: int, claim: str, table: pd.DataFrame, learner: str, hop: int) -> Row:
    """`learner`'s fraction of manifold at `hop` on a Fig. 2-like table: the mean over distances of the ratio of
    their mean throughputs on the draws both ran, its interval with the draws resampled within each distance."""
    ratio = paired_ratio(table, (learner, hop), ("manifold", hop)).dropna()
    pairs = paired_draws(table, (learner, hop), ("manifold", hop))
    groups = [(p["top"].to_numpy(), p["bottom"].to_numpy()) for d, p in pairs.groupby(level="distance_m")]
    interval = intervals.stratified_mean_ratio_interval(groups, np.random.default_rng(0))
    measured = "n/a"
    if len(ratio):
        measured = f"{number(float(ratio.mean()))} {interval_text(interval)} (per distance {_span(ratio)})"
    how = (
        "mean over distances of learner / manifold, mean sum rates on the draws both ran; "
        f"{intervals.LEVEL:.0%} interval: the draws resampled within each distance ({interval.draws} draws)"
    )
    needed = needed_text(interval, float(ratio.mean())) if len(ratio) else ""
    fewest = min(len(a) for a, _ in groups) if groups else 0
    coverage = coverage_text(intervals.Interval(0.0, 0.0, intervals.LEVEL, fewest, "percentile"))
    return _row(claim_number, claim, "not stated", measured, how, "n/a", needed, coverage)


def fraction_claims(fig2: pd.DataFrame | None, fig3: pd.DataFrame | None) -> list[Row]:
    """Claim 6: each learner as a fraction of manifold, on Fig. 2 per hop and on Fig. 3 per transmit power."""
    rows = []
    for learner in LEARNERS:
        for hop in (1, 2):
            claim = f"{learner} / manifold, Fig. 2, {'one hop' if hop == 1 else 'two hops'}"
            if fig2 is None or not _has(fig2, learner, hop) or not _has(fig2, "manifold", hop):
                rows.append(_absent(6, claim, "not stated", f"{learner} and manifold (hop {hop}) rows in Fig. 2"))
                continue
            rows.append(fraction_row(6, claim, fig2, learner, hop))
    table = _per_learner(fig3)
    for learner in LEARNERS:
        claim = f"{learner} / its reference, Fig. 3"
        part = table.get(learner)
        if part is None or part["reference_bps_hz"].isna().all():
            rows.append(_absent(6, claim, "not stated", f"{learner} rows with reference_bps_hz in the Fig. 3 table"))
            continue
        claim = f"{learner} / {' / '.join(dict.fromkeys(part['reference']))}, Fig. 3"
        spans = " / ".join(
            f"[{number(r.final_fraction_of_reference_ci_low)}, {number(r.final_fraction_of_reference_ci_high)}]"
            for r in part.itertuples()
        )
        measured = f"{_per_power(part['final_fraction_of_reference'], part['pt_w'])} {spans}"
        how = (
            "final reward / mean reference_bps_hz (the same channels); "
            f"{intervals.LEVEL:.0%} interval: a ratio of means over the seeds"
        )
        seeds = int(part["seeds"].min())
        widest = part.assign(w=part["final_fraction_of_reference_ci_high"] - part["final_fraction_of_reference_ci_low"])
        w = widest.loc[widest["w"].idxmax()] if widest["w"].notna().any() else None
        evidence = ("", "")
        if w is not None:
            span = intervals.Interval(
                float(w["final_fraction_of_reference_ci_low"]),
                float(w["final_fraction_of_reference_ci_high"]),
                intervals.LEVEL,
                seeds,
                intervals.ratio_method(seeds),
            )
            evidence = needed_text(span, float(w["final_fraction_of_reference"])), coverage_text(span)
        rows.append(_row(6, claim, "not stated", measured, how, "n/a", *evidence))
    return rows


def _per_learner(fig3: pd.DataFrame | None) -> dict[str, pd.DataFrame]:
    """Per method of the Fig. 3 table: its rows of `rewards.reference_table` (one per transmit power, ascending)."""
    if fig3 is None:
        return {}
    table = rewards.reference_table(fig3).sort_values("pt_w")
    return {str(method): part for method, part in table.groupby("method", sort=False)}


# --- claims 4 and 5: Fig. 3 ---------------------------------------------------------------------------------------


def reward_claims(fig3: pd.DataFrame | None) -> list[Row]:
    """Claims 4 (the final reward rises with P_t) and 5 (it settles sooner at the lowest power than at the
    highest), per learner in the Fig. 3 table, decided over the seeds: the interval of the difference of the
    seeds' means (`intervals.difference_interval`) between each power and the next (claim 4) and between the
    highest and the lowest power's steps to settle (claim 5)."""
    rises, faster = "the reward rises with Pt", "learning settles faster at 5 W than at 30 W"
    table = _per_learner(fig3)
    seeds = rewards.seed_table(fig3) if fig3 is not None else None
    rows = []
    for learner in LEARNERS:
        part = table.get(learner)
        if part is None or seeds is None:
            what = f"{learner} rows in the Fig. 3 table"
            rows += [
                _absent(4, f"{rises}, {learner}", "rises", what),
                _absent(5, f"{faster}, {learner}", "faster at 5 W", what),
            ]
            continue
        mine = seeds[seeds["method"] == learner]
        by_power = [mine[mine["pt_w"] == p] for p in part["pt_w"]]
        final = part["final_reward"].to_numpy(float)
        steps_up = [
            intervals.difference_interval(b["final_reward"].to_numpy(), a["final_reward"].to_numpy())
            for a, b in itertools.pairwise(by_power)
        ]
        how = (
            "final reward: mean (bit/s/Hz) over the last 10 % of steps and the seeds; holds: every step up in Pt "
            f"with the {intervals.LEVEL:.0%} interval of its difference over the seeds (Welch) above 0"
        )
        holds = combined_verdict(intervals.verdict(span, low=0.0) for span in steps_up) if steps_up else "undecided"
        spans = " / ".join(
            f"[{number(r.final_reward_ci_low)}, {number(r.final_reward_ci_high)}]" for r in part.itertuples()
        )
        measured = f"{_per_power(final, part['pt_w'])} {spans}"
        coverage = coverage_text(steps_up[0]) if steps_up else ""
        rows.append(_row(4, f"{rises}, {learner}", "rises", measured, how, holds, "", coverage))
        steps, evaluations = part["steps_to_90pct"], part["evaluations_to_90pct"]
        if bool((steps == 0).all()):  # its start is already within 90 % of its end: no curve to settle
            continue
        measured = (
            f"{_per_power(steps, part['pt_w'])}: steps ({' / '.join(number(e) for e in evaluations)} evaluations)"
        )
        lowest, highest = by_power[0]["steps_to_90pct"].to_numpy(), by_power[-1]["steps_to_90pct"].to_numpy()
        sooner = intervals.difference_interval(highest, lowest)
        measured += f"; highest - lowest Pt {number(float(highest.mean() - lowest.mean()))} {interval_text(sooner)}"
        how = (
            "mean over seeds, first step at 90 % of the final running average; holds: the interval of the "
            "highest Pt's steps less the lowest's (Welch, over the seeds) above 0"
        )
        holds = intervals.verdict(sooner, low=0.0) if len(part) > 1 else "undecided"
        rows.append(_row(5, f"{faster}, {learner}", "faster at 5 W", measured, how, holds, "", coverage_text(sooner)))
    return rows


def claims(
    fig2: pd.DataFrame | None,
    fig3: pd.DataFrame | None,
    sensitivity_table: pd.DataFrame | None,
    size_rows: pd.DataFrame | None = None,
    motion_rows: pd.DataFrame | None = None,
    tracking: pd.DataFrame | None = None,
    scene: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """Every claim's row (`CLAIM_COLUMNS`), ordered by claim number; a table that is None reads "not measured"."""
    rows = [
        *range_claims(fig2),
        *regime_claims(sensitivity_table),
        *ao_claims(fig2),
        *hop_claims(fig2),
        *reward_claims(fig3),
        *fraction_claims(fig2, fig3),
        *wavefront_claims(size_rows),
        *motion_claims(motion_rows),
        *tracking_claims(tracking),
        *scene_claims(scene),
    ]
    table = pd.DataFrame(rows, columns=list(CLAIM_COLUMNS))
    return table.sort_values("#", key=lambda s: s.astype(int), kind="stable").reset_index(drop=True)


# --- BENCHMARKS.md's targets (declared in `benchmarks`), from make bench's bench.csv ----------------------------

TARGET_COLUMNS = ("benchmark", "size", "measured", "target", "met?")


def _metric(bench: pd.DataFrame, benchmark: str, size: str, metric: str) -> float:
    """The value of bench.csv's (last) row (benchmark, size, metric); NaN where there is none."""
    rows = bench[(bench["benchmark"] == benchmark) & (bench["size"] == size) & (bench["metric"] == metric)]
    return float(rows["value"].iloc[-1]) if len(rows) else math.nan


def _target_row(t: benchmarks.Target, bench: pd.DataFrame) -> tuple[str, ...]:
    value, size = _metric(bench, t.benchmark, t.size, t.metric), t.size if t.size_label is None else t.size_label
    if not math.isfinite(value):
        return t.label, size, NOT_MEASURED, t.target, NOT_MEASURED
    measured = f"{number(value)} {t.unit}"
    if t.also is not None and math.isfinite(extra := _metric(bench, t.benchmark, t.size, t.also[0])):
        measured += f", {number(extra)} {t.also[1]}"
    return t.label, size, measured, t.target, _yes(t.met(value))


def bench_targets(bench: pd.DataFrame) -> pd.DataFrame:
    """BENCHMARKS.md's targets (`TARGET_COLUMNS`) from `make bench`'s rows (`benchmarks.BENCH_COLUMNS`): each
    target's measured value and whether it is met, "not measured" where bench.csv lacks it. The sum-rate cost is
    linear when its cost per realization and cascade unit (ns) grows at most `benchmarks.LINEAR_SLACK` times over
    `benchmarks.LINEAR_SIZES`."""
    rows = [_target_row(t, bench) for t in benchmarks.TARGETS]
    sizes, slack = benchmarks.LINEAR_SIZES, benchmarks.LINEAR_SLACK
    first, last = (_metric(bench, "sum_rate", size, "ns_per_cascade_element") for size in sizes)
    target = f"linear in Σ_i N_i N_(i−1) (cost per unit within {slack:g}x)"
    cost = ["sum_rate cost", f"{sizes[0]} → {sizes[1]}", NOT_MEASURED, target, NOT_MEASURED]
    if math.isfinite(first) and math.isfinite(last):
        cost[2] = f"{number(first)} → {number(last)} ns per realization and unit of Σ N_i N_(i−1)"
        cost[4] = _yes(last <= slack * first)
    rows.insert(3, tuple(cost))
    return pd.DataFrame(rows, columns=list(TARGET_COLUMNS))
