"""`make bench` (`python -m ristool.bench speed`): speed of ristool's batched paths on this machine, written to
results/bench/bench.csv.

Rows: `benchmarks.BENCH_COLUMNS` (benchmark, size, metric, value, unit; BENCHMARKS.md). Each timing is the best
of a few repeats after a warm-up, so start-up and one-time compilation are excluded; the machine's measured
complex matrix-multiply throughput is recorded too, so that the other figures can be read as a share of what the
machine can do. Beside the table: sum_rate_scaling.png (`figures.sum_rate_scaling`).

    python -m ristool.bench speed [--quick] [--device cpu|cuda] [--out results/bench/bench.csv]
"""

from __future__ import annotations

import platform
from collections.abc import Iterator
from itertools import islice
from pathlib import Path

import pandas as pd
import torch

from ristool.bench.timing import channels_for, in_fresh_process, write_png
from ristool.benchmarks import Row, row, write_rows
from ristool.config.compose import load_config
from ristool.errors import RistoolError
from ristool.figures import sum_rate_scaling
from ristool.methods import get_method
from ristool.rl.diagnostics import full_buffer_peak_mib, step_flops
from ristool.rl.learners import DdpgLearner, make_learner
from ristool.rl.loop import Step, run_episode
from ristool.system_model import DTYPES, effective_channel, resolve_device, sum_rate
from ristool.timing import best_time, one_thread


def matmul_gflops(device: torch.device) -> float:
    """Measured complex64 batched matrix-multiply throughput, 8 real flops per complex multiply-add."""
    a = torch.randn(64, 128, 128, dtype=torch.complex64, device=device)
    b = torch.randn(64, 128, 128, dtype=torch.complex64, device=device)
    seconds = best_time(lambda: a @ b, repeats=5, device=device)
    return 8 * 64 * 128**3 / seconds / 1e9


def memory_gb_s(device: torch.device) -> float:
    """Measured copy bandwidth (read + write) on 64 MiB float32 tensors, GB/s."""
    a = torch.ones(16 * 2**20, device=device)
    b = torch.empty_like(a)
    seconds = best_time(lambda: b.copy_(a), repeats=5, device=device)
    return 2 * a.numel() * 4 / seconds / 1e9


def cascade_size(elements: list[int], antennas: int) -> int:
    """Sum_i N_i N_(i-1), N_0 = M: the term the effective channel's cost should grow with."""
    sizes = [antennas, *elements]
    return sum(sizes[i] * sizes[i - 1] for i in range(1, len(sizes)))


def bench_sum_rate_grid(hop: int, n: int, k: int, m: int, device: torch.device) -> list[Row]:
    """Sum-rate evaluation (effective channel, SINR, rate) on random channels of the given size: realizations per
    second, nanoseconds per realization and cascade element, and the share of the measured matmul throughput."""
    elements = [n] * hop
    size_term = cascade_size(elements, m)
    R = int(min(1024, max(8, 4e6 // size_term)))
    g = torch.Generator().manual_seed(0)
    dtype = DTYPES["complex64"]

    def cn(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, dtype=dtype, generator=g).to(device)

    W, F = cn(R, k, m), cn(R, m, k)
    H = [cn(R, elements[0], m)] + [cn(R, elements[i], elements[i - 1]) for i in range(1, hop)]
    G = [cn(R, k, e) for e in elements]
    thetas = [
        torch.polar(torch.ones(R, e), torch.rand(R, e, generator=g)).to(device=device, dtype=dtype) for e in elements
    ]
    seconds = best_time(lambda: sum_rate(effective_channel(W, H, G, thetas), F, 1.0), 5, device)
    # per realization: the cascade H_i X (i >= 2), each G_i X, and h F
    complex_macs = (size_term - elements[0] * m) * m + sum(k * e * m for e in elements) + k * m * k
    size = f"hop{hop}_n{n}_k{k}"
    return [
        row("sum_rate", size, "realizations_per_s", R / seconds, "1/s"),
        row("sum_rate", size, "cascade_size", float(size_term), "1"),
        row("sum_rate", size, "ns_per_cascade_element", seconds / R / size_term * 1e9, "ns"),
        row("sum_rate", size, "gflops", 8 * complex_macs * R / seconds / 1e9, "GFLOP/s"),
    ]


def reproduce_rows(path: Path = Path("results/reproduce_times.csv")) -> list[Row]:
    """The wall time of each stage of the last `make reproduce`, if one has run here."""
    if not path.is_file():
        return []
    times = pd.read_csv(path)
    stages = zip(times["stage"], times["wall_s"], strict=True)
    rows = [row("reproduce", "quick", f"{stage}_wall_s", float(t), "s") for stage, t in stages]
    return [*rows, row("reproduce", "quick", "total_wall_s", float(times["wall_s"].sum()), "s")]


def bench_method(name: str, size: str, overrides: list[str], device: torch.device, repeats: int) -> list[Row]:
    overrides = [f"method={name}", *overrides]
    channels = channels_for(overrides, device)
    cfg = load_config(overrides).method
    solver = get_method(name)
    R = channels.shape[0]
    seconds = best_time(lambda: solver(cfg, channels, torch.Generator().manual_seed(0)), repeats, device)
    return [
        row(name, size, "s_per_realization", seconds / R, "s"),
        row(name, size, "realizations_per_s", R / seconds, "1/s"),
    ]


def ddpg_episode(
    overrides: list[str], device: torch.device, steps: int, method: str = "ddpg"
) -> tuple[DdpgLearner, Iterator[Step]]:
    """`method`'s agent on one realization of `overrides`, seeded 0, and its episode of `steps` steps (not begun)."""
    cfg = load_config([f"method={method}", *overrides, "profile.realizations=1"])
    channels = channels_for([f"method={method}", *overrides, "profile.realizations=1"], device)
    learner = make_learner(cfg.method, channels, steps, torch.Generator().manual_seed(0))
    assert isinstance(learner, DdpgLearner)
    return learner, run_episode(learner, channels, steps)


def bench_ddpg_step(size: str, overrides: list[str], device: torch.device, steps: int, method: str = "ddpg") -> Row:
    """Environment steps per second of Algorithm 1 (the shared loop, `rl.loop`) with `method`'s settings."""
    _, played = ddpg_episode(overrides, device, 20 + 2 * steps, method)

    def run(n: int) -> None:
        for _ in islice(played, n):
            pass

    run(20)
    seconds = best_time(lambda: run(steps), 1, device)
    name = "ddpg_step" if method == "ddpg" else f"{method}_step"
    return row(name, size, "steps_per_s", steps / seconds, "1/s")


def ddpg_memory_probe(overrides: list[str]) -> float:
    """Peak resident memory (MiB) of this process once a DDPG agent of `overrides` has played 30 steps with its
    replay buffer full (`rl.diagnostics.full_buffer_peak_mib`); run in a fresh process (`bench_ddpg_memory`)."""
    steps = load_config(overrides).profile.steps_per_episode
    return full_buffer_peak_mib(*ddpg_episode(overrides, torch.device("cpu"), steps))


def bench_ddpg_memory(size: str, overrides: list[str]) -> Row:
    """Peak resident memory (MiB) of a DDPG process at `size` with a full replay buffer of the paper's 100,000."""
    peak = in_fresh_process("ristool.bench.speed:ddpg_memory_probe", overrides, one_thread=False)
    if isinstance(peak, str):
        raise RistoolError(f"the DDPG memory probe failed: {peak}")
    return row("ddpg_memory", size, "peak_rss_mib", peak, "MiB")


SPEED_BUDGETS = {"es": 20_000, "ddpg_hybrid": 2_000}
"""`make bench`'s time-to-quality budgets (reward evaluations of es, steps of ddpg_hybrid): es reaches 0.95 on
both channels within them; `make bench-quality` runs QUALITY_BUDGETS."""
QUALITY_BUDGETS = {"es": 200_000, "ddpg_hybrid": 20_000}


def time_to_quality_rows(budgets: dict[str, int]) -> list[Row]:
    """Reward evaluations and wall seconds (one thread, CPU) until method=es and ddpg_hybrid first reach 0.90 and
    0.95 of manifold on one channel of Fig. 3 and one of Fig. 2 at two hops (`bench.learners.trace_learner`; NaN:
    not within `budgets`, es's in reward evaluations, ddpg_hybrid's in steps, also written as rows)."""
    from ristool.bench.learners import SETTINGS, trace_learner

    rows: list[Row] = []
    with one_thread():
        trace_learner([*SETTINGS["fig3 20 W seed 5"], "method=es"], 500, ())  # warm-up
        for size, setting in (("fig3", "fig3 20 W seed 5"), ("fig2_hop2_10m", "fig2 2 hops 10 m")):
            for method, budget in budgets.items():
                traced = trace_learner([*SETTINGS[setting], f"method={method}"], budget, (), (0.90, 0.95))
                benchmark = f"{method}_to_quality"
                unit = "evaluations" if method == "es" else "steps"
                rows.append(row(benchmark, size, "budget", budget, unit))
                for target in ("0.90", "0.95"):
                    for what, unit in (("evaluations", "evaluations"), ("seconds", "s")):
                        value = traced[f"{what} to {target}"]
                        rows.append(row(benchmark, size, f"{what}_to_{target}_of_manifold", value, unit))
    return rows


def run_quality(out: Path) -> None:
    """`make bench-quality`: the time-to-quality rows at QUALITY_BUDGETS, written to `out` and printed."""
    table = write_rows(time_to_quality_rows(QUALITY_BUDGETS), out)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"written to {out}")


def sum_rate_grid(quick: bool) -> list[tuple[int, int, int]]:
    """(hop, N_i, K) of the sum-rate rows, M = 8: the hop count at N = 64, N = 16..512 at two hops (fig2's size
    hop2_n128_k8 among them; BENCHMARKS.md's "linear in the cascade" rests on N = 128..512), and K = 4..32 at
    hop2_n64 (fig3's size hop2_n64_k4 among them). Quick: two small sizes."""
    if quick:
        return [(1, 16, 4), (2, 64, 8)]
    grid = {(hop, 64, 8) for hop in (1, 2, 3, 4)}
    grid |= {(2, n, 8) for n in (16, 32, 64, 128, 256, 512)}
    grid |= {(2, 64, k) for k in (4, 8, 16, 32)}
    return sorted(grid)


def run_benchmarks(device: torch.device, quick: bool) -> list[Row]:
    rows = [row("matmul_c64", "64x128x128", "gflops", matmul_gflops(device), "GFLOP/s")]
    batch = 8 if quick else 32
    common = [f"device={device.type}", f"profile.realizations={batch}"]
    fig3 = ["system=fig3", *common]
    fig2 = ["system=fig2", *common]
    rows.append(row("memory_copy", "64MiB", "gb_per_s", memory_gb_s(device), "GB/s"))
    for hop, n, k in sum_rate_grid(quick):
        rows += bench_sum_rate_grid(hop, n, k, 8, device)
    repeats = 1 if quick else 2
    rows += bench_method("manifold", "fig3", fig3, device, repeats)
    rows += bench_method("manifold", "fig2", fig2, device, repeats)
    fixed = ["method.max_iterations=30", "method.tolerance=0", "method.restarts=1"]
    for n in (16, 32, 64, 128, 256):
        size = f"hop2_n{n}_k4"
        overrides = ["system=fig3", *common, f"elements={n}", *fixed]
        rows += [r for r in bench_method("manifold", size, overrides, device, 1) if r["metric"] == "s_per_realization"]
    for hop in (1, 2, 3, 4):
        size = f"hop{hop}_n64_k4"
        overrides = ["system=fig3", *common, f"hop={hop}", *fixed]
        rows += [r for r in bench_method("manifold", size, overrides, device, 1) if r["metric"] == "s_per_realization"]
    gflops = float(rows[0]["value"])  # type: ignore[arg-type]
    fig2_ddpg = [*fig2, "users=32"]  # the Fig. 2 DDPG size: M 8, K 32, two hops of 128
    for size, overrides in (("fig3", fig3), ("fig2", fig2_ddpg)):
        step = bench_ddpg_step(size, overrides, device, steps=100 if quick else 300)
        flops = step_flops(*ddpg_episode(overrides, torch.device("cpu"), 100))
        share = flops * float(step["value"]) / (gflops * 1e9)  # type: ignore[arg-type]
        rows += [step, row("ddpg_step", size, "matmul_share", share, "1")]
    rows.append(bench_ddpg_step("fig3", fig3, device, steps=100 if quick else 300, method="ddpg_hybrid"))
    rows.append(bench_ddpg_memory("fig2", ["system=fig2", "users=32", "profile=paper", "device=cpu"]))
    rows += time_to_quality_rows({m: b // 10 for m, b in SPEED_BUDGETS.items()} if quick else SPEED_BUDGETS)
    ao_batch = ["profile.realizations=2" if quick else "profile.realizations=3", "device=cpu", "hop=1"]
    rows += bench_method("ao", "fig3_hop1", ["system=fig3", *ao_batch], torch.device("cpu"), 1)
    rows += bench_method("ao", "hop1_n128_k8", ["system=fig2", *ao_batch], torch.device("cpu"), 1)
    return rows + reproduce_rows()


def run(device_name: str, quick: bool, out: Path) -> None:
    """Every row on `device_name`, written to `out` (and the scaling figure beside it), then printed."""
    device = resolve_device(device_name)
    table = write_rows(run_benchmarks(device, quick), out)
    write_png(sum_rate_scaling.render(table)[0], out.with_name("sum_rate_scaling.png"))
    cpu = platform.processor() or platform.machine()
    print(f"device {device} ({cpu}, {torch.get_num_threads()} threads), torch {torch.__version__}")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"written to {out}")
