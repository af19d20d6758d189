"""ristool's command line: parse, compose the config, dispatch to a job, print its summary.

    ristool evaluate method=zf distance=10 pt=10
    ristool generate system=fig3 profile.realizations=100
    ristool sweep method=zf,manifold distance=1:20 output_dir=results/fig2
    ristool plot fig2
    ristool report --update REPRODUCTION.md          (the paper's claims from the saved tables)
    ristool config system=fig3 method=ddpg_hybrid     (the resolved config, every key and its value)

Everything after the job name is a Hydra override (key=value, group=option). Bad input ends in one line on
stderr and exit code 2. The jobs run through `ristool.api`, which Python callers use directly.
"""

from __future__ import annotations

import sys
import textwrap
from dataclasses import MISSING, fields

import typer

from ristool import __version__
from ristool.config.schema import GROUP_OPTION_SCHEMAS, METHODS, PLUGINS, RootConfig
from ristool.errors import RistoolError

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1  # a job or the launcher failed (the input was fine)


def _groups_epilog() -> str:
    from ristool.config.compose import group_options

    try:
        groups = group_options()
    except RistoolError as error:
        return str(error)
    lines = ["Config groups (choose with GROUP=OPTION):"]
    groups.update(group_options(sweep=True))
    lines += [f"  {group:<9} {' | '.join(options)}" for group, options in groups.items()]
    lines += ["Methods (method=NAME):"]
    lines += [f"  {name:<12} {method.help}" for name, method in METHODS.items()]
    top = [f.name for f in fields(RootConfig) if f.default_factory is MISSING and f.name not in GROUP_OPTION_SCHEMAS]
    lines += textwrap.wrap(f"Top-level keys: {', '.join(top)}.", width=100)
    lines += [
        "Nested keys by their path, e.g. system.noise_figure_db=7 scenario.user_half_width_m=2 ris.phase_bits=2.",
        "launcher: sweep only (ristool sweep launcher=slurm launcher.partition=gpu ...).",
    ]
    return "\n\n".join(["\b\n" + "\n".join(lines)])


EPILOG = _groups_epilog()
OVERRIDES = typer.Argument(None, help="Hydra overrides: key=value or group=option.", show_default=False)

app = typer.Typer(
    name="ristool",
    help="Hybrid beamforming experiments for RIS-empowered multi-hop THz links (DDPG and classical benchmarks).",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {' '.join(message.split())}", err=True)
    return typer.Exit(EXIT_BAD_INPUT)


@app.command(
    epilog=EPILOG,
    help=f"Run a beamformer (method={'|'.join(METHODS)}) on channel realizations: metrics.csv, solution.npz.",
)
def evaluate(overrides: list[str] = OVERRIDES) -> None:
    from ristool import api
    from ristool.terminal import print_summary

    try:
        result = api.evaluate(*(overrides or []))
    except RistoolError as error:
        raise _fail(str(error)) from None
    print_summary(result.summary, title=f"evaluate: {result.summary['method']}")


@app.command(epilog=EPILOG)
def generate(overrides: list[str] = OVERRIDES) -> None:
    """Draw the channel realizations the config describes and write them to channels.npz."""
    from ristool import api
    from ristool.terminal import print_summary

    try:
        result = api.generate(*(overrides or []))
    except RistoolError as error:
        raise _fail(str(error)) from None
    print_summary(result.summary, title="generate")


@app.command(epilog=EPILOG)
def train(overrides: list[str] = OVERRIDES) -> None:
    """Train the DDPG agent (Algorithm 1); writes rewards.csv and checkpoint.pt, resume=true continues a run."""
    from ristool import api
    from ristool.terminal import print_summary

    try:
        result = api.train(*(overrides or []))
    except RistoolError as error:
        raise _fail(str(error)) from None
    print_summary(result.summary, title=f"train: {result.method} (rewards in bit/s/Hz)")


@app.command(epilog=EPILOG)
def sweep(overrides: list[str] = OVERRIDES) -> None:
    """Run a grid of jobs through a Hydra launcher and aggregate them into results.parquet and results.csv.

    \b
    Values: a:b (inclusive, step 1), a:b:step, x,y,z. Sweep keys: job=evaluate|train,
    launcher=basic|joblib|submitit_local|slurm (settings launcher.KEY=VALUE), output_dir (the sweep folder).
    A rerun with the same output_dir skips finished jobs and redoes unfinished ones.
      ristool sweep method=zf,manifold hop=1,2 distance=1:20 output_dir=results/fig2
      ristool sweep job=train system=fig3 pt=5,20,30 seed=0:2 launcher=slurm launcher.partition=gpu
    """
    from ristool import api
    from ristool.sweeps.driver import LaunchError
    from ristool.terminal import print_sweep

    try:
        result = api.sweep(*(overrides or []))
    except RistoolError as error:
        raise _fail(str(error)) from None
    except LaunchError as error:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(EXIT_FAILED) from None
    print_sweep(result)
    if result.failures:
        raise typer.Exit(EXIT_FAILED)


@app.command(name="config", epilog=EPILOG)
def show_config(overrides: list[str] = OVERRIDES) -> None:
    """Print the resolved config that these overrides give (every key and its value, as a run's config.yaml
    holds it), without running anything."""
    from ristool import api
    from ristool.config.compose import to_yaml

    try:
        cfg = api.config(*(overrides or []))
    except RistoolError as error:
        raise _fail(str(error)) from None
    typer.echo(to_yaml(cfg), nl=False)


@app.command()
def plot(
    figure: str = typer.Argument(
        ...,
        help="fig2 (throughput versus distance), fig3 (reward versus step), sensitivity (reach versus the open knobs)"
        ", size (reach versus elements per RIS, plane against spherical waves), motion (sum rate versus user"
        " speed, each decision after its latency) or raytrace (throughput versus distance in a traced scene beside"
        " a stochastic model).",
    ),
    results_dir: str = typer.Option(None, "--results", help="The sweep folder to read (default results/FIGURE)."),
    figures_dir: str = typer.Option("results/figures", "--out", help="Where FIGURE.png and FIGURE.pdf go."),
    x: str = typer.Option(
        "step", "--x", help="fig3's axis: step, or evaluations (a panel per P_t, every learner on one log axis)."
    ),
) -> None:
    """Render a figure from saved sweep results (never recomputes): PNG and PDF in results/figures/."""
    from ristool.jobs.plot import plot as run_plot

    try:
        written = run_plot(figure, results_dir, figures_dir, x)
    except RistoolError as error:
        raise _fail(str(error)) from None
    for path in written:
        typer.echo(str(path))


@app.command()
def report(
    fig2_dir: str = typer.Option("results/fig2", "--fig2", help="The Fig. 2 sweep folder (results.parquet/csv)."),
    fig3_dir: str = typer.Option("results/fig3", "--fig3", help="The Fig. 3 training sweep folder (rewards)."),
    sensitivity_dir: str = typer.Option("results/sensitivity", "--sensitivity", help="make sensitivity's folder."),
    size_dir: str = typer.Option("results/size", "--size", help="make size's folder (claim 7)."),
    motion_dir: str = typer.Option("results/motion", "--motion", help="make motion's folder (claim 8)."),
    tracking_csv: str = typer.Option(
        "results/bench/motion/tracking_shares.csv", "--tracking", help="make motion's trackers (claim 8 per channel)."
    ),
    raytrace_dir: str = typer.Option("results/raytrace", "--raytrace", help="make raytrace's folder (claim 9)."),
    out_dir: str = typer.Option("results/figures", "--out", help="Where claims.md/csv (and bench.md/csv) go."),
    bench_csv: str = typer.Option("results/bench/bench.csv", "--bench", help="make bench's table, if there."),
    update: list[str] = typer.Option(None, "--update", help="A document whose report/ blocks to fill (repeatable)."),  # noqa: B008
) -> None:
    """The paper's claims against the saved sweeps (a folder without its table: not measured), and BENCHMARKS.md's
    targets against make bench's bench.csv: claims.md/csv and bench.md/csv in results/figures/."""
    from pathlib import Path

    from ristool.jobs.report import report as run_report

    try:
        documents = [Path(document) for document in update or []]
        folders = (Path(fig2_dir), Path(fig3_dir), Path(sensitivity_dir))
        lines = run_report(
            *folders,
            Path(out_dir),
            documents,
            Path(bench_csv),
            Path(size_dir),
            Path(motion_dir),
            Path(tracking_csv),
            Path(raytrace_dir),
        )
    except RistoolError as error:
        raise _fail(str(error)) from None
    for line in lines:
        typer.echo(line)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"ristool {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
) -> None:
    """Hybrid beamforming experiments for RIS-empowered multi-hop THz links."""
    for reason in PLUGINS.errors:  # a broken plugin is named, once per command; the built-in methods work on
        typer.echo(f"warning: {reason}", err=True)


def main(argv: list[str] | None = None) -> None:
    """Console entry point: usage errors (unknown job, bad option) become one line and exit code 2."""
    try:
        code = app(args=argv, prog_name="ristool", standalone_mode=False)
    except typer.Exit as stop:
        sys.exit(stop.exit_code)
    except typer.TyperException as error:  # usage errors: unknown command, unknown option
        if type(error).__name__ == "NoArgsIsHelpError":  # a bare `ristool`: the help, as typer prints it (stderr)
            error.show()  # type: ignore[attr-defined]
            sys.exit(int(getattr(error, "exit_code", EXIT_BAD_INPUT)))
        typer.echo(f"error: {' '.join(error.format_message().split())} (see 'ristool --help')", err=True)
        sys.exit(max(int(getattr(error, "exit_code", EXIT_BAD_INPUT)), 1))
    except (typer.Abort, KeyboardInterrupt):
        typer.echo("error: interrupted", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)
