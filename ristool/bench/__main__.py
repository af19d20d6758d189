"""`python -m ristool.bench FAMILY`: parses the family's options and dispatches to its module (see __init__)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

app = typer.Typer(
    help="ristool's measurements, one family per command; each writes CSV and markdown tables.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
Documents = Annotated[list[Path] | None, typer.Option(help="fill these documents' blocks from --out instead")]


def assembled(family: Any, out: Path, documents: list[Path] | None) -> bool:
    """With `--assemble`: the documents' blocks filled from `out` (`family.assemble`), said; False without."""
    if documents:
        print("\n".join(family.assemble(out, documents)) or "no table of --out has a block there")
    return bool(documents)


def checked(part: str, parts: tuple[str, ...]) -> str:
    """`part`, one of the family's `parts`, or a usage error naming them."""
    if part not in parts:
        raise typer.BadParameter(f"--part {part!r}: expected one of {', '.join(parts)}")
    return part


@app.command()
def speed(
    quick: Annotated[bool, typer.Option(help="smaller batches, one repeat (a smoke run)")] = False,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto")] = "cpu",
    out: Annotated[Path, typer.Option(help="the table (the scaling figure goes beside it)")] = Path(
        "results/bench/bench.csv"
    ),
) -> None:
    """Speed of the batched paths on this machine (`make bench`): results/bench/bench.csv."""
    from ristool.bench import speed as family

    family.run(device, quick, out)


@app.command()
def quality(
    out: Annotated[Path, typer.Option(help="the table, read by ristool report beside bench.csv")] = Path(
        "results/bench/quality.csv"
    ),
) -> None:
    """The learners' time to 0.90 and 0.95 of manifold at the long budgets (`make bench-quality`, about 13 min)."""
    from ristool.bench import speed as family

    family.run_quality(out)


@app.command()
def ddpg(
    stage: Annotated[list[str] | None, typer.Option(help="a stage number of ddpg.STAGES, or all (repeatable)")] = None,
    start: Annotated[int, typer.Option("--from", help="with --stage all: start at this stage number")] = 0,
    variants: Annotated[list[str] | None, typer.Option(help="a grid of your own instead: these variants")] = None,
    powers: Annotated[list[float] | None, typer.Option(help="the grid's P_t (W); default 5 and 30")] = None,
    seeds: Annotated[list[int] | None, typer.Option(help="the grid's seeds; default 0 and 1")] = None,
    episodes: int = 2,
    steps: int = 2000,
    system: str = "fig3",
    out: Path = Path("results/ablation"),
    assemble: Documents = None,
) -> None:
    """The DDPG ablation: each variant as a fraction of manifold on the same channel (docs/ablation.md)."""
    from ristool.bench import ddpg as family
    from ristool.timing import one_thread

    if assembled(family, out, assemble):
        return
    with one_thread():
        run_ddpg(stage, start, variants, powers, seeds, episodes, steps, system, out)


def run_ddpg(
    stage: list[str] | None,
    start: int,
    variants: list[str] | None,
    powers: list[float] | None,
    seeds: list[int] | None,
    episodes: int,
    steps: int,
    system: str,
    out: Path,
) -> None:
    """The ablation's grid of your own, or its declared stages."""
    from ristool.bench import ddpg as family
    from ristool.tables import Rows, write_table

    if variants:
        unknown = [v for v in variants if v not in family.VARIANTS]
        if unknown:
            raise typer.BadParameter(f"unknown variant {unknown[0]}; expected one of {', '.join(family.VARIANTS)}")
        rows = Rows(out, "rows")
        family.run_grid(rows, variants, powers or [5.0, 30.0], seeds or [0, 1], episodes, steps, system)
        write_table(family.ablation_table(list(rows)), out, family.TABLE)
        return
    numbers = sorted({s.number for s in family.STAGES})
    chosen = [n for n in numbers if n >= start] if stage in (None, ["all"]) else [int(n) for n in stage or []]
    for number in chosen:
        for one in (s for s in family.STAGES if s.number == number):
            family.run_stage(one, out)


@app.command()
def learners(
    part: Annotated[str, typer.Option(help="ablation, ceiling, fig3, fig2, quality or equal")] = "",
    out: Path = Path("results/learners"),
    draws: Annotated[int, typer.Option(help="fig2: draws per point")] = 8,
    assemble: Documents = None,
) -> None:
    """The learners at equal reward evaluations, as fractions of manifold (docs/ablation.md, BENCHMARKS.md)."""
    from ristool.bench import learners as family
    from ristool.tables import markdown

    if not assembled(family, out, assemble):
        print(markdown(family.run(checked(part, family.PARTS), out, draws)))


@app.command()
def sb3(
    system: str = "fig3",
    pt: Annotated[float, typer.Option(help="P_t (W)")] = 30.0,
    seed: int = 0,
    steps: int = 1000,
    out: Path = Path("results/bench"),
) -> None:
    """Stable-Baselines3's TD3 beside ristool's two agents, same channel and budget (needs the bench extra)."""
    from ristool.bench import sb3 as family
    from ristool.tables import markdown

    print(markdown(family.run(system, pt, seed, steps, out)))


@app.command()
def diagnose(
    pt: Annotated[float, typer.Option(help="P_t (W)")] = 30.0,
    seed: int = 0,
    steps: Annotated[int, typer.Option(help="steps of episode 0")] = 2000,
    later: Annotated[int, typer.Option(help="steps of episode 1, per carry-over case")] = 1000,
    overrides: Annotated[
        list[str] | None, typer.Argument(help="config overrides of the agent", show_default=False)
    ] = None,
) -> None:
    """Why Table I's agent stalls: carry-over, saturation, dead units, the critic's gradient (docs/ablation.md)."""
    from ristool.bench import diagnose as family

    family.run(pt, seed, steps, later, overrides or [])


@app.command(name="ao-quality")
def ao_quality(
    cases: Annotated[str, typer.Option(help="NAME:DRAWS, comma-separated")] = "",
    ao: Annotated[str, typer.Option(help="overrides of method=ao, space-separated")] = "",
    restarts: Annotated[int, typer.Option(help="the reference's manifold restarts")] = 16,
    starts: Annotated[int, typer.Option(help="the reference's coordinate-ascent starts")] = 16,
    fig2: Annotated[str, typer.Option(help="distances (m), comma-separated: time the Fig. 2 AO stage instead")] = "",
    fig2_draws: Annotated[int, typer.Option(help="draws per distance of --fig2")] = 2,
    out: Path = Path("results/ao_quality"),
) -> None:
    """AO against an independent reference (manifold with restarts, coordinate ascent), and its cost (BENCHMARKS.md)."""
    from ristool.bench import ao_quality as family
    from ristool.tables import markdown

    if fig2:
        print(markdown(family.run_fig2_cost([float(d) for d in fig2.split(",")], fig2_draws, out)))
        return
    chosen = cases.split(",") if cases else family.CASES
    print(markdown(family.run(chosen, ao.split(), restarts, starts, out)))


@app.command()
def latency(
    part: Annotated[str, typer.Option(help="latency, policy, warm or training")] = "",
    out: Path = Path("results/latency"),
    figure: Annotated[Path | None, typer.Option(help="--part latency: latency.png's copy here too")] = None,
    training_figure: Annotated[
        Path | None, typer.Option(help="--part training: policy_training.png's copy here too")
    ] = None,
    bench_csv: Annotated[
        Path | None, typer.Option(help="--part latency: the policy's rows in bench.csv's columns")
    ] = None,
    assemble: Documents = None,
) -> None:
    """A decision's time against its quality; the unfolded policy's generalisation, training curves, es from it.
    Nothing is written outside --out but the copies asked for."""
    from ristool.bench import latency as family
    from ristool.tables import markdown

    if not assembled(family, out, assemble):
        copies = family.Copies(figure, training_figure, bench_csv)
        print(markdown(family.run(checked(part, family.PARTS), out, copies)))


@app.command()
def scaling(
    out: Path = Path("results/scaling"),
    draws: Annotated[int, typer.Option(help="realizations per point below N = 4,096 (one there)")] = 2,
    large_n: Annotated[
        bool, typer.Option("--large-n", help="manifold's settings against its defaults, es at N = 1,024, instead")
    ] = False,
    assemble: Documents = None,
) -> None:
    """Every method's time and peak memory per realization against N, one thread, with the fitted exponent."""
    from ristool.bench import scaling as family
    from ristool.tables import markdown

    if not assembled(family, out, assemble):
        print(markdown(family.run_large_n(out) if large_n else family.run("scaling", out, draws)))


@app.command()
def motion(
    out: Path = Path("results/bench/motion"),
    policy: Annotated[Path, typer.Option(help="the trained policy (make motion trains it)")] = Path(
        "results/models/motion/fig3/checkpoint.pt"
    ),
    channels: Annotated[bool, typer.Option(help="the study across channel models instead (about 5 min)")] = False,
    tracking: Annotated[
        bool, typer.Option(help="warm-started trackers on four channel models instead (with --policy, if there)")
    ] = False,
    figure: Annotated[Path | None, typer.Option(help="with --channels: a copy of its figure")] = None,
    assemble: Documents = None,
) -> None:
    """How short a decision's latency must be for a moving user: the policy and ZF at set latencies, 0.3-3 m/s;
    with --channels, manifold's decision on every channel model; with --tracking, warm-started trackers."""
    from ristool.bench import motion as family
    from ristool.tables import markdown

    if not assembled(family, out, assemble):
        if channels:
            table = family.run_channels(out, figure)
        else:
            table = family.run_tracking(out, policy) if tracking else family.run(out, policy)
        print(markdown(table))


@app.command()
def raytrace(out: Path = Path("results/bench/raytrace"), assemble: Documents = None) -> None:
    """What one traced realization of Fig. 3's two-hop chain costs in the street canyon, one thread, per arrays form."""
    from ristool.bench import raytrace as family
    from ristool.tables import markdown

    if not assembled(family, out, assemble):
        print(markdown(family.run(out)))


@app.command()
def memory(
    setting: Annotated[list[str] | None, typer.Option(help="fig2 or fig3 (repeatable); both by default")] = None,
    out: Annotated[Path, typer.Option(help="the folder of memory.csv and memory.md")] = Path("results/bench"),
) -> None:
    """Peak memory of train and evaluate at both paper settings, each command in a process of its own
    (`make memory`, about 2 min on 2 cores): results/bench/memory.csv."""
    from ristool.bench import memory as family
    from ristool.tables import markdown

    print(markdown(family.run(out, setting)))


def main() -> None:
    from ristool.errors import RistoolError

    try:
        app()
    except RistoolError as error:
        typer.echo(f"error: {error}", err=True)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
