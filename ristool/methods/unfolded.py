"""`method=unfolded`: the unfolded policy's decisions (`beamforming.unfolded_layers.decide`), with the coefficients a
training run learned (`method.checkpoint=PATH`, from `ristool train method=unfolded`) or untrained (none given:
the plain algorithm).

On the CPU every realization is decided on its own, as a receiver meets it: one channel's arrays in, F and
every RIS's phases out, by the compiled ascent (`beamforming.unfolded_compiled`, `method.compiled`, the default)
or the numpy reference (`method.compiled=false`; the two agree to float tolerance), timed (`decision_s` in metrics.csv; the first decision is repeated once, untimed,
so that every time is warm). On a GPU the R realizations are decided in one batch (`decision_s` is then the
batch's time over R). A checkpoint is read once per process: a second solve with the same file (same path,
size and modification time) takes the parameters from memory (`rl.unfolded_training.read_parameters`).
`initial_bps_hz` is the untrained policy's rate on the same draw (learning off), so a summary's
`sum_rate_over_initial` is the learning's share; `evaluations` is 0 (a decision evaluates no reward).

By default a decision then climbs (`method.climb_iterations`, `climbed_decisions`): manifold's compiled ascent
from the policy's decision, the spectral phases and a random draw, the best kept, timed with the policy in
`decision_s`; `method.climb_iterations=0` is the policy's decision alone (docs/model.md, "The fast method").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import torch

from ristool.beamforming.unfolded_layers import Decision, decide, neutral
from ristool.channels.channel_set import Channels
from ristool.config.schema import ClimbStart, ManifoldConfig, UnfoldedConfig
from ristool.errors import RistoolError
from ristool.methods.base import Solution, runs_compiled
from ristool.methods.manifold import compiled_problem, drawn_phases
from ristool.rl.unfolded_training import Parameters, read_parameters
from ristool.timing import time_each, timed


def parameters(cfg: UnfoldedConfig) -> Parameters:
    """`cfg.checkpoint`'s learned coefficients (refused where its layers or start differ from cfg's), or the
    neutral ones of `cfg.layers` layers."""
    if not cfg.checkpoint:
        return Parameters(neutral(cfg.layers), cfg.start_sweeps)
    trained = read_parameters(cfg.checkpoint)
    if (trained.layers, trained.start_sweeps) != (cfg.layers, cfg.start_sweeps):
        raise RistoolError(
            f"checkpoint {cfg.checkpoint}: made with method.layers={trained.layers} and "
            f"method.start_sweeps={trained.start_sweeps}, but this config has {cfg.layers} and {cfg.start_sweeps}"
        )
    return trained


def single_decisions(
    channels: Channels, parameters: Parameters, start: list[torch.Tensor] | None = None, compiled: bool = True
) -> Callable[[int], Decision[np.ndarray]]:
    """decide(r): realization r decided on its own from its numpy arrays (CPU), from `start`'s phases where given,
    by the compiled ascent (`compiled`) or the numpy reference; the arrays are taken from the tensors (and the
    compiled ascent's buffers allocated) once, before any decision."""
    W, H, G = (
        channels.W.numpy(),
        [h.numpy() for h in channels.H],
        [None if g is None else g.numpy() for g in channels.G],
    )
    initial = None if start is None else [t.numpy().astype(W.dtype) for t in start]
    if compiled:  # numba is imported here, by a process that decides, not by every one that imports the methods
        from ristool.beamforming.unfolded_compiled import compiled_decisions

        c, sweeps = parameters.coefficients, parameters.start_sweeps
        return compiled_decisions(W, H, G, channels.pt_w, channels.noise_w, c, sweeps, initial)

    def one(r: int) -> Decision[np.ndarray]:
        G_r = [None if g is None else g[r] for g in G]
        c, sweeps = parameters.coefficients, parameters.start_sweeps
        initial_r = None if initial is None else [t[r] for t in initial]
        return decide(W[r], [h[r] for h in H], G_r, channels.pt_w, channels.noise_w, c, sweeps, initial_r)

    return one


def climb_config(cfg: UnfoldedConfig) -> ManifoldConfig:
    """The climbs' keys: manifold's defaults, one restart for each of `climb_starts`, cut at `climb_iterations`
    (each also stops at manifold's tolerance), with `climb_wmmse_steps` WMMSE updates an iteration."""
    return replace(
        ManifoldConfig(),
        restarts=len(cfg.climb_starts),
        max_iterations=cfg.climb_iterations,
        wmmse_steps=cfg.climb_wmmse_steps,
    )


def climbed_decisions(
    cfg: UnfoldedConfig,
    channels: Channels,
    parameters: Parameters,
    generator: torch.Generator,
    start: list[torch.Tensor] | None = None,
    compiled: bool = True,
) -> Callable[[int], Decision[np.ndarray]]:
    """decide(r): realization r's policy decision (`single_decisions`, compiled or not), then the compiled manifold
    ascent (`beamforming.manifold_compiled.solve_draw`) from each of `cfg.climb_starts` for `climb_iterations`
    iterations, the best of them (and of method=random's phases with the better closed form) kept: the policy
    proposes a basin, the spectral and random starts offer others, and a short climb picks the highest. The random
    starts are realization r's own draws (`manifold.drawn_phases`), so a decision does not depend on the batch."""
    from ristool.beamforming.manifold_compiled import DRAWN, SPECTRAL, WARM, draw_solver, outputs

    policy = single_decisions(channels, parameters, start, compiled)
    climb = climb_config(cfg)
    kind = {ClimbStart.policy: WARM, ClimbStart.spectral: SPECTRAL, ClimbStart.random: DRAWN}
    kinds = np.array([kind[s] for s in cfg.climb_starts], np.int64)  # `manifold_compiled.Starts.kinds`
    drawn = drawn_phases(climb.restarts, channels, generator)
    chain, settings, starts = compiled_problem(climb, channels, drawn, None, kinds)
    out = outputs(chain, settings)
    solve = draw_solver(chain, settings, starts, out)

    def one(r: int) -> Decision[np.ndarray]:
        proposed = policy(r)
        starts.F[r] = proposed.F
        for i, theta in enumerate(proposed.thetas):
            starts.thetas[i][r, 0] = theta
        solve(r)
        return Decision(out.F[r].copy(), [t[r].copy() for t in out.thetas])

    return one


def decide_climbing(
    cfg: UnfoldedConfig,
    channels: Channels,
    parameters: Parameters,
    generator: torch.Generator,
    start: list[torch.Tensor] | None = None,
    compiled: bool = True,
) -> tuple[Decision[torch.Tensor], np.ndarray]:
    """Every realization decided on its own by `climbed_decisions` on the CPU (a GPU's channels are copied there:
    the climbs are compiled for the CPU), each timed alone after a warm one, BLAS on one thread."""
    from ristool.beamforming.manifold_compiled import one_blas_thread

    on_cpu = channels.map(lambda x: x.cpu())
    initial = None if start is None else [t.cpu() for t in start]
    decide = climbed_decisions(cfg, on_cpu, parameters, generator, initial, compiled)
    with one_blas_thread():
        return stacked(time_each(decide, channels.shape[0]))


def decide_singly(
    channels: Channels, parameters: Parameters, start: list[torch.Tensor] | None = None, compiled: bool = True
) -> tuple[Decision[torch.Tensor], np.ndarray]:
    """Every realization decided on its own (`single_decisions`), each decision timed alone after a warm one
    (`timing.time_each`): (the decisions stacked as tensors, seconds [R])."""
    return stacked(time_each(single_decisions(channels, parameters, start, compiled), channels.shape[0]))


def stacked(
    timed_decisions: tuple[list[Decision[np.ndarray]], np.ndarray],
) -> tuple[Decision[torch.Tensor], np.ndarray]:
    """(decisions one a realization, seconds [R]) as (one Decision of stacked tensors, seconds)."""
    decisions, seconds = timed_decisions
    F = torch.from_numpy(np.stack([d.F for d in decisions]))
    thetas = [torch.from_numpy(np.stack([d.thetas[i] for d in decisions])) for i in range(len(decisions[0].thetas))]
    return Decision(F, thetas), seconds


def decide_all(
    channels: Channels, parameters: Parameters, start: list[torch.Tensor] | None = None
) -> Decision[torch.Tensor]:
    """The R realizations decided in one batch of torch tensors (from `start`'s phases where given); the
    coefficients go in as numbers (nothing to differentiate), so the neutral layers take the plain step's
    shortcuts."""
    c, sweeps = parameters.coefficients, parameters.start_sweeps
    initial = None if start is None else [t.to(channels.W) for t in start]
    return decide(channels.W, channels.H, channels.G, channels.pt_w, channels.noise_w, c, sweeps, initial)


def decide_batch(
    channels: Channels, parameters: Parameters, start: list[torch.Tensor] | None = None
) -> tuple[Decision[torch.Tensor], np.ndarray]:
    """The R realizations in one batch (a GPU's way), timed after a warm-up batch: (the decision, the batch's
    seconds over R [R])."""
    decide_all(channels, parameters, start)
    decision, seconds = timed(lambda: decide_all(channels, parameters, start), channels.W.device)
    return decision, np.full(channels.shape[0], seconds / channels.shape[0])


def solve_unfolded(
    cfg: UnfoldedConfig, channels: Channels, generator: torch.Generator, start: Solution | None = None
) -> Solution:
    """The policy's decisions; `start`: a previous decision, whose phases the start sweeps begin from instead of
    theta = 1 (a warm start)."""
    chosen = parameters(cfg)
    initial = None if start is None else start.thetas
    compiled = runs_compiled(cfg.compiled, channels)  # refuses method.compiled=true on a GPU
    if cfg.climb_iterations > 0:
        decision, seconds = decide_climbing(cfg, channels, chosen, generator, initial, compiled)
    elif channels.W.device.type == "cpu":
        decision, seconds = decide_singly(channels, chosen, initial, compiled)
    else:
        decision, seconds = decide_batch(channels, chosen, initial)
    F = decision.F.to(channels.W.device)
    thetas = [t.to(channels.W.device) for t in decision.thetas]
    if cfg.checkpoint:
        untrained = Parameters(neutral(cfg.layers), cfg.start_sweeps)
        untrained_decision = decide_all(channels, untrained, initial)
        initial_rate = channels.sum_rates(untrained_decision.F, untrained_decision.thetas)
    else:
        initial_rate = channels.sum_rates(F, thetas)
    R = channels.shape[0]
    extras = {
        "decision_s": seconds,
        "evaluations": np.zeros(R),
        "initial_bps_hz": initial_rate.double().cpu().numpy(),
    }
    return Solution(F=F, thetas=thetas, extras=extras)
