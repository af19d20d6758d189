"""`ristool report`: the claims table and BENCHMARKS.md's targets from small fixture tables, checked against numbers
computed here from the fixtures alone; absent and malformed tables; the documents' generated blocks."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from ristool.benchmarks import MOTION_TRACKING_COLUMNS
from ristool.claims import CLAIM_COLUMNS, NOT_MEASURED, claims
from ristool.cli import app
from ristool.tables import marker

runner = CliRunner()
DISTANCES = np.array([2.0, 4.0, 6.0, 8.0, 10.0, 12.0])
SPREAD = {0: 1.2, 1: 0.8, 2: 1.5}  # a draw's factor on every scheme's curve: draws 0 and 1 average to 1
# (method, hop) -> (throughput at 2 m in bit/s, decay per metre, draws): each curve is a * exp(-b (d - 2))
SCHEMES = {
    ("zf", 0): (4e9, 0.4, 2),
    ("manifold", 1): (5e9, 0.18, 3),
    ("manifold", 2): (3e9, 0.01, 3),  # never below 1 Gbit/s on the grid: censored
    ("ao", 1): (5.2e9, 0.18, 3),
    ("ddpg_hybrid", 1): (3e9, 0.2, 2),
    ("ddpg_hybrid", 2): (2e9, 0.12, 2),
    ("es", 1): (5.1e9, 0.181, 2),
    ("es", 2): (4e9, 0.02, 2),
}


def fig2_table() -> pd.DataFrame:
    rows = []
    for (method, hop), (a, b, draws) in SCHEMES.items():
        for d in DISTANCES:
            for draw in range(draws):
                throughput = a * math.exp(-b * (d - 2)) * SPREAD[draw]
                rows.append(
                    {"method": method, "hop": hop, "distance_m": d, "seed": 0, "realization": draw,
                     "throughput_bps": throughput, "sum_rate_bps_hz": throughput / 12e9}
                )  # fmt: skip
    return pd.DataFrame(rows)


def fig3_table() -> pd.DataFrame:
    """Two learners at 5 and 30 W, two seeds of 100 steps; reward a saturating curve, average its running mean."""
    parts = []
    steps = np.arange(100)
    for method, scale in (("ddpg_hybrid", 0.8), ("es", 0.95)):
        for pt, tau in ((5.0, 10.0), (30.0, 30.0)):
            for seed in (0, 1):
                reward = scale * pt / 10 * (1 - np.exp(-(steps + 1) / tau)) * (1 + 0.02 * seed)
                parts.append(
                    pd.DataFrame(
                        {"method": method, "pt_w": pt, "seed": seed, "step": steps, "reward": reward,
                         "average_reward": np.cumsum(reward) / (steps + 1), "reference_bps_hz": pt / 10,
                         "evaluations": 33 * steps + 34}
                    )
                )  # fmt: skip
    return pd.concat(parts, ignore_index=True)


def bench_table() -> pd.DataFrame:
    rows = [
        ("ddpg_step", "fig3", "steps_per_s", 66.7, "1/s"),
        ("ddpg_step", "fig2", "steps_per_s", 25.0, "1/s"),
        ("ddpg_memory", "fig2", "peak_rss_mib", 1895.0, "MiB"),
        ("sum_rate", "hop2_n128_k8", "ns_per_cascade_element", 0.65, "ns"),
        ("sum_rate", "hop2_n512_k8", "ns_per_cascade_element", 0.71, "ns"),
        ("manifold", "fig3", "s_per_realization", 0.086, "s"),
        ("es_to_quality", "fig3", "seconds_to_0.95_of_manifold", 0.375, "s"),
        ("es_to_quality", "fig3", "evaluations_to_0.95_of_manifold", 1223.0, "evaluations"),
    ]
    return pd.DataFrame(rows, columns=["benchmark", "size", "metric", "value", "unit"])


# --- the expected numbers, computed here -----------------------------------------------------------------------


def mean_curve(table: pd.DataFrame, method: str, hop: int) -> dict[float, float]:
    rows = table[(table["method"] == method) & (table["hop"] == hop)]
    return {d: float(rows[rows["distance_m"] == d]["throughput_bps"].mean()) for d in DISTANCES}


def crossing(curve: dict[float, float]) -> tuple[float, bool]:
    """Where the curve first falls below 1e9, linear in log-throughput between neighbours."""
    points = sorted(curve.items())
    for (d0, t0), (d1, t1) in zip(points, points[1:], strict=False):
        if t1 < 1e9 <= t0:
            return d0 + (math.log(t0) - math.log(1e9)) / (math.log(t0) - math.log(t1)) * (d1 - d0), False
    return points[-1][0], True


def paired(table: pd.DataFrame, top: tuple[str, int], bottom: tuple[str, int]) -> dict[float, float]:
    """Per distance: mean over the draws both schemes ran of top's throughput / the same of bottom's."""
    out = {}
    for d in DISTANCES:
        rows = {
            s: table[(table["method"] == s[0]) & (table["hop"] == s[1]) & (table["distance_m"] == d)]
            for s in (top, bottom)
        }
        common = set(rows[top]["realization"]) & set(rows[bottom]["realization"])
        means = [rows[s][rows[s]["realization"].isin(common)]["throughput_bps"].mean() for s in (top, bottom)]
        out[d] = means[0] / means[1]
    return out  # fmt: skip


def numbers_in(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"\d+(?:\.\d+)?", text)]


def row(table: pd.DataFrame, claim: str) -> pd.Series:
    (index,) = np.flatnonzero(table["claim"] == claim)
    return table.iloc[index]


def close(measured: float, expected: float) -> bool:
    """Equal to the table's rounding: three decimals below 1, two below 10, one below 100."""
    return measured == pytest.approx(expected, rel=0.006, abs=0.0006)


# --- tests ---------------------------------------------------------------------------------------------------------


def write_fixtures(tmp_path):
    fig2, fig3 = tmp_path / "fig2", tmp_path / "fig3"
    fig2.mkdir()
    fig3.mkdir()
    fig2_table().to_parquet(fig2 / "results.parquet")
    fig3_table().to_csv(fig3 / "rewards.csv", index=False)
    bench = tmp_path / "bench.csv"
    bench_table().to_csv(bench, index=False)
    return fig2, fig3, bench


def invoke(tmp_path, *extra: str, fig2=None, fig3=None, bench=None, size=None, motion=None, tracking=None):
    args = ["report", "--fig2", str(fig2 or tmp_path / "none"), "--fig3", str(fig3 or tmp_path / "none")]
    args += ["--sensitivity", str(tmp_path / "none"), "--size", str(size or tmp_path / "none")]
    args += ["--motion", str(motion or tmp_path / "none"), "--tracking", str(tracking or tmp_path / "none.csv")]
    args += ["--raytrace", str(tmp_path / "none")]
    args += ["--out", str(tmp_path / "out")]
    args += ["--bench", str(bench or tmp_path / "none.csv"), *extra]
    return runner.invoke(app, args)


def test_report_writes_the_claims_from_the_tables(tmp_path):
    fig2, fig3, bench = write_fixtures(tmp_path)
    result = invoke(tmp_path, fig2=fig2, fig3=fig3, bench=bench)
    assert result.exit_code == 0, result.output
    out = tmp_path / "out"
    table = pd.read_csv(out / "claims.csv", dtype=str, keep_default_na=False)
    assert tuple(table.columns) == CLAIM_COLUMNS
    assert (out / "claims.md").read_text().startswith("| # | claim | paper | measured | how | holds |")
    data = fig2_table()

    # claim 1: each reach, and the ratios to ZF and to one hop
    reach = {scheme: crossing(mean_curve(data, *scheme)) for scheme in SCHEMES}
    zf, one, two = reach[("zf", 0)], reach[("ddpg_hybrid", 1)], reach[("ddpg_hybrid", 2)]
    assert not zf[1] and not one[1] and not two[1]
    assert numbers_in(row(table, "1 Gbit/s reach, ZF, no RIS")["measured"])[0] == pytest.approx(zf[0], abs=0.051)
    assert numbers_in(row(table, "1 Gbit/s reach, DDPG hybrid, 2-hop")["measured"])[0] == pytest.approx(
        two[0], abs=0.051
    )
    assert row(table, "1 Gbit/s reach, manifold, 2-hop")["measured"].startswith("> 12.0 m [")
    to_zf = row(table, "reach of ddpg_hybrid, two hops / ZF")
    assert close(numbers_in(to_zf["measured"])[0], two[0] / zf[0])
    low, high = numbers_in(to_zf["measured"])[1:3]  # the ratio's interval, around the point
    assert low <= two[0] / zf[0] <= high
    assert to_zf["holds"] == (
        "yes" if 1.35 <= low and high <= 1.65 else "no" if high < 1.35 or low > 1.65 else "undecided"
    )
    to_one = row(table, "reach of ddpg_hybrid, two hops / ddpg_hybrid, one hop")
    assert close(numbers_in(to_one["measured"])[0], two[0] / one[0])
    bound = row(table, "reach of manifold, two hops / ZF")  # a censored reach: a lower bound, past the paper's
    assert bound["measured"].startswith("> ") and close(numbers_in(bound["measured"])[0], 12.0 / zf[0])
    assert bound["holds"] == "no"

    # claim 2: AO against each learner, per distance on the draws both ran (es ran draws 0 and 1 only)
    ratio = paired(data, ("ao", 1), ("es", 1))
    measured = numbers_in(row(table, "AO / es, one hop")["measured"])
    assert close(measured[0], min(ratio.values())) and close(measured[1], max(ratio.values()))
    assert row(table, "AO / es, one hop")["holds"] == ("yes" if all(1 <= r <= 1.1 for r in ratio.values()) else "no")
    assert row(table, "AO / ddpg, one hop")["holds"] == NOT_MEASURED  # no ddpg rows in the fixture

    # claim 3: the share of distances where two hops are at least one hop
    curves = {hop: mean_curve(data, "ddpg_hybrid", hop) for hop in (1, 2)}
    ahead = [curves[2][d] >= curves[1][d] for d in DISTANCES]
    best = row(table, "two hops best over nearly all of 1-20 m, ddpg_hybrid")
    assert close(numbers_in(best["measured"])[0], sum(ahead) / len(ahead))
    assert sum(ahead) / len(ahead) < 0.9 and best["holds"] in ("no", "undecided")  # 2 draws: the intervals decide

    # claims 4 and 5: the final reward per power, the steps to 90 % of the final average
    rewards = fig3_table()
    for learner in ("ddpg_hybrid", "es"):
        rows = rewards[rewards["method"] == learner]
        final = [rows[(rows["pt_w"] == pt) & (rows["step"] >= 89.1)]["reward"].mean() for pt in (5.0, 30.0)]
        rises = row(table, f"the reward rises with Pt, {learner}")
        assert all(close(m, e) for m, e in zip(numbers_in(rises["measured"])[:2], final, strict=True))
        assert rises["holds"] == "yes"
        settle = []
        for pt in (5.0, 30.0):
            runs = [rows[(rows["pt_w"] == pt) & (rows["seed"] == seed)] for seed in (0, 1)]
            firsts = [int(r["step"][r["average_reward"] >= 0.9 * r["average_reward"].iloc[-1]].iloc[0]) for r in runs]
            settle.append(sum(firsts) / 2)
        faster = row(table, f"learning settles faster at 5 W than at 30 W, {learner}")
        assert all(close(m, e) for m, e in zip(numbers_in(faster["measured"])[:2], settle, strict=True))
        assert faster["holds"] == ("yes" if settle[0] < settle[1] else "no")
        evaluations = numbers_in(faster["measured"].split("(")[1].split(")")[0])
        assert all(close(m, 33 * e + 34) for m, e in zip(evaluations, settle, strict=True))

        # claim 6 on Fig. 3: the final reward over the mean of reference_bps_hz
        fraction = row(table, f"{learner} / manifold, Fig. 3")
        expected = [f / (pt / 10) for f, pt in zip(final, (5.0, 30.0), strict=True)]
        assert all(close(m, e) for m, e in zip(numbers_in(fraction["measured"])[:2], expected, strict=True))

    # claim 6 on Fig. 2: the mean over distances of learner / manifold on the same draws
    for hop in (1, 2):
        expected = float(np.mean(list(paired(data, ("es", hop), ("manifold", hop)).values())))
        name = f"es / manifold, Fig. 2, {'one hop' if hop == 1 else 'two hops'}"
        assert close(numbers_in(row(table, name)["measured"])[0], expected)

    # the sensitivity folder is absent: its claims are not measured, and nothing fails
    regime = table[table["claim"].str.contains("open knobs")]
    assert list(regime["measured"]) == [NOT_MEASURED] and list(regime["holds"]) == [NOT_MEASURED]


def test_report_writes_the_benchmark_targets(tmp_path):
    _, _, bench = write_fixtures(tmp_path)
    result = invoke(tmp_path, bench=bench)
    assert result.exit_code == 0, result.output
    targets = pd.read_csv(tmp_path / "out" / "bench.csv", dtype=str, keep_default_na=False)
    assert list(targets.columns) == ["benchmark", "size", "measured", "target", "met?"]
    met = dict(zip(targets["benchmark"] + " " + targets["size"], targets["met?"], strict=True))
    assert met["ddpg_step (1 env step + 1 minibatch update, widths 256/256) fig3"] == "no"  # 66.7 < 100
    assert met["ddpg_step fig2 (K = 32)"] == "yes"  # 25 >= 20
    assert met["ddpg_memory (full replay buffer of 100,000) fig2 (K = 32)"] == "yes"  # 1895 MiB < 2e9 B
    assert met["sum_rate cost hop2_n128_k8 → hop2_n512_k8"] == "yes"  # 0.71 / 0.65 within 1.25
    assert met["es: 0.95 of manifold on one Fig. 3 channel fig3"] == "yes"
    assert (
        met["ao (to convergence) hop1_n128_k8"] == NOT_MEASURED
        and met["`make reproduce`, quick profile "] == NOT_MEASURED
    )
    measured = dict(zip(targets["benchmark"] + " " + targets["size"], targets["measured"], strict=True))
    assert measured["manifold fig3"] == "0.086 s per realization"
    assert numbers_in(measured["es: 0.95 of manifold on one Fig. 3 channel fig3"]) == [0.375, 1223]


def test_report_without_tables_says_not_measured(tmp_path):
    result = invoke(tmp_path)
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "out" / "claims.csv", dtype=str, keep_default_na=False)
    assert set(table["measured"]) == {NOT_MEASURED} and set(table["holds"]) == {NOT_MEASURED}
    assert set(table["#"]) == {"1", "2", "3", "4", "5", "6", "7", "8", "9"}
    assert not (tmp_path / "out" / "bench.csv").exists()  # no bench.csv: no targets table


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("results.csv", b"method,hop\nzf,0\n"),
        ("results.csv", b"\x00\x01garbage"),
        ("results.csv", b"method,hop,distance_m,throughput_bps\nzf,0,far,1e9\n"),
    ],
)
def test_a_malformed_table_is_one_line_and_writes_nothing(tmp_path, name, content):
    fig2 = tmp_path / "fig2"
    fig2.mkdir()
    (fig2 / name).write_bytes(content)
    result = invoke(tmp_path, fig2=fig2)
    assert result.exit_code == 2
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert str(fig2) in result.output
    assert not (tmp_path / "out").exists()


def test_a_malformed_bench_csv_is_one_line(tmp_path):
    bench = tmp_path / "bench.csv"
    bench.write_text("benchmark,size\nddpg_step,fig3\n")
    result = invoke(tmp_path, bench=bench)
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1 and str(bench) in result.output


def test_update_fills_the_blocks_and_leaves_the_rest_byte_identical(tmp_path):
    fig2, fig3, bench = write_fixtures(tmp_path)
    claims_begin, claims_end = marker("report/claims")
    bench_begin, bench_end = marker("report/bench")
    head = "# Doc\n\nSome prose, with unicode: Σ ≥ 1.\n   indented, trailing spaces   \n\n"
    middle = "\n\nBetween the blocks.\n\n"
    tail = "\n\nThe end, no newline at the end"
    document = tmp_path / "doc.md"
    document.write_bytes(
        (f"{head}{claims_begin}\n| old | table |\n{claims_end}{middle}{bench_begin}\nold\n{bench_end}{tail}").encode()
    )
    result = invoke(tmp_path, "--update", str(document), fig2=fig2, fig3=fig3, bench=bench)
    assert result.exit_code == 0, result.output
    out = tmp_path / "out"
    expected = (
        f"{head}{claims_begin}\n{(out / 'claims.md').read_text()}{claims_end}"
        f"{middle}{bench_begin}\n{(out / 'bench.md').read_text()}{bench_end}{tail}"
    )
    assert document.read_bytes() == expected.encode()
    assert f"{document}: claims" in result.output and f"{document}: bench" in result.output


def test_update_of_a_document_with_the_claims_block_alone_fills_it_and_writes_the_targets_beside(tmp_path):
    """bench.csv is there but the document holds no bench block (REPRODUCTION.md): its claims block is filled, the
    targets go to --out only."""
    fig2, fig3, bench = write_fixtures(tmp_path)
    begin, end = marker("report/claims")
    document = tmp_path / "doc.md"
    document.write_text(f"head\n{begin}\nold\n{end}\ntail\n")
    result = invoke(tmp_path, "--update", str(document), fig2=fig2, fig3=fig3, bench=bench)
    assert result.exit_code == 0, result.output
    assert document.read_text() == f"head\n{begin}\n{(tmp_path / 'out' / 'claims.md').read_text()}{end}\ntail\n"
    assert (tmp_path / "out" / "bench.md").is_file()
    assert f"{document}: claims" in result.output and f"{document}: bench" not in result.output


CLAIMS_BEGIN, CLAIMS_END = marker("report/claims")
BENCH_BEGIN, BENCH_END = marker("report/bench")


@pytest.mark.parametrize(
    ("content", "bench_there", "what"),
    [
        ("no blocks here\n", True, "no block report/claims or report/bench to fill"),
        (f"{marker('learners/fig3')[0]}\nx\n{marker('learners/fig3')[1]}\n", True, "no block report/claims"),
        (f"head\n{CLAIMS_BEGIN}\nold table, never closed\n", True, "the block report/claims is not closed"),
        (f"{CLAIMS_BEGIN}\nold\n{BENCH_BEGIN}\nold\n{BENCH_END}\n", True, "the block report/claims is not closed"),
        (f"{CLAIMS_END}\nold\n{CLAIMS_BEGIN}\n", True, f"'{CLAIMS_END}' without its begin marker"),
        (f"{BENCH_BEGIN}\nold\n{BENCH_END}\n", False, "its block report/bench needs"),
    ],
)
def test_update_of_a_document_with_no_block_to_fill_or_one_not_closed_is_one_line_and_writes_nothing(
    tmp_path, content, bench_there, what
):
    fig2, fig3, bench = write_fixtures(tmp_path)
    document = tmp_path / "doc.md"
    document.write_text(content)
    result = invoke(tmp_path, "--update", str(document), fig2=fig2, fig3=fig3, bench=bench if bench_there else None)
    assert result.exit_code == 2
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    message = " ".join(result.output.split())
    assert str(document) in message and what in message, message
    assert document.read_text() == content
    assert not (tmp_path / "out").exists()  # checked before anything is written


def test_update_of_a_missing_document_is_one_line(tmp_path):
    result = invoke(tmp_path, "--update", str(tmp_path / "missing.md"))
    assert result.exit_code == 2 and "missing.md" in result.output and len(result.output.strip().splitlines()) == 1


def test_the_report_says_how_far_the_plane_wave_figure_is_from_the_spherical_one(tmp_path):
    """Claim 7 from a size sweep: spherical throughput 0.8x the plane one's for two hops at N = 1,024 (its reach
    and 10 m, 20 m points all shift), 1.02x elsewhere; holds where every ratio is within 10 %."""
    distances = np.arange(5.0, 65.0, 5.0)
    rows = []
    for method, hop in (("zf", 0), ("manifold", 2)):
        for elements in (64, 1024):
            for wavefront, factor in (("plane", 1.0), ("spherical", 0.8 if (hop, elements) == (2, 1024) else 1.02)):
                for draw, spread in enumerate((0.999, 1.001)):  # two draws, the same in both wavefronts
                    throughput = spread * factor * 1e9 * np.exp(-(distances - 30.0) / 5.0)
                    rows.append(
                        pd.DataFrame(
                            {
                                "method": method,
                                "hop": hop,
                                "distance_m": distances,
                                "seed": 0,
                                "realization": draw,
                                "throughput_bps": throughput,
                                "elements": elements,
                                "channel.wavefront": wavefront,
                            }
                        )
                    )
    size = tmp_path / "size"
    size.mkdir()
    pd.concat(rows).to_csv(size / "results.csv", index=False)
    result = invoke(tmp_path, size=size)
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "out" / "claims.csv", dtype=str, keep_default_na=False)
    seven = table[table["#"] == "7"].set_index("claim")
    zf = seven.loc["plane-wave links (the paper's reading) against spherical waves, same draws, ZF, no RIS"]
    two = seven.loc["plane-wave links (the paper's reading) against spherical waves, same draws, manifold, 2-hop"]
    assert zf["holds"] == "yes" and two["holds"] == "no"
    assert "10 m 1.02" in zf["measured"] and "over N = 64-1,024" in zf["measured"]
    assert "10 m 0.800-1.02" in two["measured"]  # 1,024: 0.8; 64: 1.02
    reach_at_0_8 = (30.0 + 5.0 * np.log(0.8)) / 30.0  # where 0.8 e^(-(d - 30) / 5) falls to 1 Gbit/s
    assert f"reach {reach_at_0_8:.3f}" in two["measured"]


def motion_rows(rates: dict[str, list[float]], static: dict[str, float], speeds=(0.0, 0.1, 0.3, 1.0, 3.0)):
    """A speed sweep's rows: two draws per (method, speed) whose mean is the given rate, static rates as given."""
    rows = []
    for method, values in rates.items():
        for speed, rate in zip(speeds, values, strict=True):
            for draw, offset in enumerate((-0.01, 0.01)):
                rows.append(
                    {
                        "method": method,
                        "speed_m_s": speed,
                        "realization": draw,
                        "sum_rate_bps_hz": rate + offset,
                        "static_bps_hz": static[method] + offset,
                        "latency_ms": {"zf": 0.7, "unfolded": 0.5, "manifold": 800.0}[method],
                        "latency_measured": True,
                        "warm_start": False,
                        "users": 4,
                        "distance_m": 10.0,
                        "pt_w": 20.0,
                    }
                )
    return pd.DataFrame(rows)


def test_the_report_says_what_each_method_keeps_at_walking_speed_and_where_it_falls_below_zf(tmp_path):
    """Claim 8 from a speed sweep: the policy keeps 0.3 / 0.8 of its static rate at 1 m/s and crosses ZF between
    1 and 3 m/s (its margin +0.1 at 1, -0.1 at 3: half-way in log speed, sqrt(3) m/s); manifold is below ZF from
    0.1 m/s on (first swept speed above 0 where it is below); ZF never falls below itself. The best at 1 m/s keeps
    0.3 / 1.0 of the static optimum: the target of 0.9 is missed."""
    rates = {
        "zf": [0.4, 0.35, 0.3, 0.2, 0.1],
        "unfolded": [0.8, 0.7, 0.5, 0.3, 0.0],
        "manifold": [1.0, 0.1, 0.1, 0.1, 0.1],
    }
    folder = tmp_path / "motion"
    folder.mkdir()
    motion_rows(rates, {"zf": 0.4, "unfolded": 0.8, "manifold": 1.0}).to_csv(folder / "results.csv", index=False)
    result = invoke(tmp_path, motion=folder)
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "out" / "claims.csv", dtype=str, keep_default_na=False)
    eight = table[table["#"] == "8"].set_index("claim")
    where = "K = 4, 10 m, P_t = 20 W"
    policy = eight.loc[f"users walking at 1 m/s, each decision after its latency, {where}, unfolded"]["measured"]
    assert policy.startswith("keeps 0.375 [") and "] of its static rate (0.5 ms, measured)" in policy
    assert f"below ZF from {np.sqrt(3):.2f} m/s" in policy
    manifold = eight.loc[f"users walking at 1 m/s, each decision after its latency, {where}, manifold"]["measured"]
    assert "below ZF from 0.100 m/s" in manifold
    zf = eight.loc[f"users walking at 1 m/s, each decision after its latency, {where}, zf"]["measured"]
    assert "what the crossing is measured against" in zf
    target = eight.loc[f"best method keeps >= 0.9 of the static optimum at 1 m/s, {where}"]
    assert target["measured"].startswith("unfolded: 0.300 [") and "of the static optimum" in target["measured"]
    low, high = numbers_in(target["measured"])[1:3]
    assert low <= 0.3 <= high < 0.9 and target["holds"] == "no"  # the interval wholly below the target


def tracking_rows(shares: dict[tuple[str, float, str], tuple[float, float, float]]) -> pd.DataFrame:
    """The trackers' table: per (channel, speed, tracker) its share of the static optimum and that share's
    interval (low, high); the kept share the same, 8 draws, cold starts."""
    rows = []
    for (channel, speed, tracker), (share, low, high) in shares.items():
        rows.append(
            {"channel": channel, "speed_m_s": speed, "tracker": tracker, "warm_start": False, "update_ms": 0.1,
             "draws": 8, "kept": share, "kept_ci_low": low, "kept_ci_high": high, "of_optimum": share,
             "of_optimum_ci_low": low, "of_optimum_ci_high": high}
        )  # fmt: skip
    return pd.DataFrame(rows, columns=list(MOTION_TRACKING_COLUMNS))


def test_claim_8_per_channel_model_takes_the_best_tracker_and_decides_by_its_interval(tmp_path):
    """On multiray at 1 m/s the better of two trackers (0.97 [0.96, 0.98]) meets the 0.95 target; on Rayleigh
    0.87 [0.80, 0.94] straddles its 0.85; los K = 7 at 3 m/s has no target and is not walking speed: no row; a
    channel with no target at walking speed gets its row with n/a."""
    shares = {
        ("multiray (eq. 1)", 1.0, "manifold"): (0.60, 0.50, 0.70),
        ("multiray (eq. 1)", 1.0, "policy"): (0.97, 0.96, 0.98),
        ("rayleigh", 1.0, "policy"): (0.87, 0.80, 0.94),
        ("los, K = 7 dB", 3.0, "policy"): (0.80, 0.70, 0.90),
        ("los, K = 3 dB", 1.0, "policy"): (0.50, 0.40, 0.60),
        ("los, K = 15 dB", 3.0, "policy"): (0.70, 0.60, 0.80),
    }
    path = tmp_path / "tracking_shares.csv"
    tracking_rows(shares).to_csv(path, index=False)
    result = invoke(tmp_path, tracking=path)
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "out" / "claims.csv", dtype=str, keep_default_na=False)
    eight = table[table["#"] == "8"].set_index("claim")
    stem = "best tracker's share of the static optimum, each update after its measured latency"
    multiray = eight.loc[f"{stem} (>= 0.95), multiray (eq. 1), 1 m/s"]
    assert multiray["holds"] == "yes" and multiray["measured"].startswith("policy (cold, 0.1 ms an update): 0.970 [")
    assert eight.loc[f"{stem} (>= 0.85), rayleigh, 1 m/s"]["holds"] == "undecided"
    assert eight.loc[f"{stem} (>= 0.9), los, K = 15 dB, 3 m/s"]["holds"] == "no"
    assert eight.loc[f"{stem} (no target set), los, K = 3 dB, 1 m/s"]["holds"] == "n/a"
    assert not any("los, K = 7 dB, 3 m/s" in claim for claim in eight.index)
    trackers = pd.read_csv(tmp_path / "out" / "trackers.csv", dtype=str, keep_default_na=False)
    assert len(trackers) == 4 and trackers["claim"].str.startswith(stem).all()  # report/trackers: these rows


def test_a_trackers_table_without_its_columns_is_named_in_one_line(tmp_path):
    path = tmp_path / "tracking_shares.csv"
    tracking_rows({("rayleigh", 1.0, "policy"): (0.9, 0.8, 1.0)}).drop(columns="of_optimum").to_csv(path, index=False)
    result = invoke(tmp_path, tracking=path)
    assert result.exit_code != 0
    assert f"{path}: lacks the columns of_optimum" in result.output and "Traceback" not in result.output
    assert not (tmp_path / "out" / "claims.csv").exists()


def test_claims_of_the_pure_function_without_tables():
    table = claims(None, None, None)
    assert tuple(table.columns) == CLAIM_COLUMNS
    assert (table["measured"] == NOT_MEASURED).all()


def test_report_finds_the_papers_regime_in_the_sensitivity_sweeps(tmp_path):
    distances = np.arange(2.0, 42.0, 2.0)
    reaches = {8.0: (10.0, 13.0, 12.0), 16.0: (10.0, 13.0, 15.0)}  # knob value -> ZF, one hop, two hops (m)
    parts = []
    for value, reach in reaches.items():
        for (method, hop), crossing_m in zip((("zf", 0), ("manifold", 1), ("manifold", 2)), reach, strict=True):
            throughput = 1e9 * np.exp(-(distances - crossing_m) / 3.0)  # log-linear: the reach is exact
            parts.append(
                pd.DataFrame({"method": method, "hop": hop, "distance_m": distances, "throughput_bps": throughput,
                              "scenario.last_ris": "fixed", "scenario.last_ris_x_m": value})
            )  # fmt: skip
    folder = tmp_path / "sensitivity"
    folder.mkdir()
    pd.concat(parts, ignore_index=True).to_csv(folder / "results.csv", index=False)
    result = runner.invoke(
        app, ["report", "--fig2", str(tmp_path / "none"), "--fig3", str(tmp_path / "none"), "--sensitivity",
              str(folder), "--out", str(tmp_path / "out"), "--bench", str(tmp_path / "none.csv")]
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "out" / "claims.csv", dtype=str, keep_default_na=False)
    regime = row(table, "a setting of the open knobs with both range ratios near the paper's")
    assert regime["holds"] == "yes"  # 15 / 10 = 1.5 and 15 / 13 = 1.15; at 8 m 1.2 and 0.92 are not
    assert regime["measured"] == f"scenario.last_ris_x_m=16.0: {15 / 10:.2f}, {15 / 13:.2f}"
    share = row(table, "two hops best over nearly all of 1-20 m, where the ratios are the paper's")
    assert share["holds"] == "yes" and share["measured"].startswith("1.00")  # two hops above one everywhere


def test_claim_5_is_not_written_for_a_learner_without_a_learning_curve():
    """A learner whose running average starts within 90 % of its end at every power (a policy deciding in one pass)
    has no curve to settle: no claim 5 row for it, while the learners that do learn keep theirs."""
    from ristool.claims import reward_claims

    table = fig3_table()
    flat = table[table["method"] == "es"].assign(method="unfolded")
    flat["reward"] = flat["pt_w"] / 10
    flat["average_reward"] = flat["reward"]
    rows = reward_claims(pd.concat([table, flat], ignore_index=True))
    settle = [row["claim"] for row in rows if row["#"] == "5"]
    assert any("ddpg_hybrid" in claim for claim in settle) and any(claim.endswith(", es") for claim in settle)
    assert not any("unfolded" in claim for claim in settle)
    assert any("unfolded" in row["claim"] for row in rows if row["#"] == "4")


def scene_table(throughputs: dict[tuple[str, str, int, float], float], draws: int = 8) -> pd.DataFrame:
    """A ray-traced study's table: per (channel, method, hop, distance) `draws` draws spread +-5 % around a mean."""
    rows = []
    spread = np.linspace(0.95, 1.05, draws)
    for (channel, method, hop, distance), mean in throughputs.items():
        for r, factor in enumerate(spread):
            rows.append({"channel": channel, "method": method, "hop": hop, "distance_m": distance, "seed": 0,
                         "realization": r, "throughput_bps": mean * factor})  # fmt: skip
    return pd.DataFrame(rows)


def test_claim_9_reads_whether_the_scene_orders_the_schemes_as_the_stochastic_model(tmp_path):
    """Rayleigh orders two hops > one hop > ZF at 10 and 20 m; the scene keeps that order at 10 m (each adjacent
    ratio's interval above 1: yes) and puts ZF above one hop at 20 m (no); claim 1 and 3's rows are read on the
    scene's rows alone."""
    means = {}
    for channel, order in (("rayleigh", {10.0: (1e9, 4e9, 8e9), 20.0: (1e8, 1e9, 3e9)}),
                           ("raytraced", {10.0: (2e8, 1e9, 3e9), 20.0: (5e8, 1e8, 2e9)})):  # fmt: skip
        for distance, (zf, one, two) in order.items():
            means.update({(channel, "zf", 0, distance): zf, (channel, "manifold", 1, distance): one})
            means[(channel, "manifold", 2, distance)] = two
    folder = tmp_path / "raytrace"
    folder.mkdir()
    scene_table(means).to_csv(folder / "results.csv", index=False)
    result = invoke(tmp_path, "--raytrace", str(folder))
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "out" / "claims.csv", dtype=str, keep_default_na=False)
    nine = table[table["#"] == "9"].set_index("claim")
    at_10 = nine.loc["Fig. 2's ordering of the schemes holds in the ray-traced scene, 10 m"]
    assert at_10["holds"] == "yes" and at_10["measured"].startswith(
        "scene: manifold, 2-hop 3.00 > manifold, 1-hop 1.00 > ZF"
    )
    at_20 = nine.loc["Fig. 2's ordering of the schemes holds in the ray-traced scene, 20 m"]
    assert (
        at_20["holds"] == "no"
        and "scene: manifold, 2-hop 2.00 > ZF, no RIS 0.500 > manifold, 1-hop 0.100" in at_20["measured"]
    )
    assert "two hops best over nearly all of 1-20 m, manifold, in the ray-traced scene" in nine.index
    assert any(claim.startswith("1 Gbit/s reach") and claim.endswith("in the ray-traced scene") for claim in nine.index)
    scene = pd.read_csv(tmp_path / "out" / "scene.csv", dtype=str, keep_default_na=False)
    assert set(scene["#"]) == {"9"} and len(scene) == len(nine)  # report/scene's block: claim 9's rows alone
