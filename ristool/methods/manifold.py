r"""`method=manifold`: WMMSE precoding alternating with Riemannian ascent on each RIS's phases, for any chain.

After Guo et al., "Weighted Sum-Rate Maximization for Reconfigurable Intelligent Surface Aided Wireless
Networks", IEEE TWC 2020 (single hop), extended here to a chain of RISs and to per-user hop masks: RIS i's phases
are updated with every other RIS and F fixed, through the affine form h = c + (D ⊙ theta_i) U
(`ristool.system_model.ris_linear_form`, `affine_channel`).

One outer iteration:
    F <- WMMSE step(s) on h(theta)                            (Shi et al. 2011; never lowers the sum rate)
    for i = 1..I:  `phase_steps` Riemannian gradient steps on the complex circle {|theta_in| = 1}:
        g   = Euclidean gradient of C(theta_i) = sum_k log2(1 + rho_k)           (autograd)
        xi  = g - Re(g ⊙ conj(theta_i)) ⊙ theta_i                               (tangent projection)
        theta_i <- (theta_i + a xi) / |theta_i + a xi|                           (retraction)
      with a backtracking (Armijo) step per realization, so no step lowers the sum rate;
      h <- c + (D ⊙ theta_i) U, the affine form's own product (no cascade recomputed).

`method.phase_step=aligned` turns each element a share a <= 1 of its way to alignment with its gradient instead,
    phi_n = arg(g_n conj(theta_in)),   theta_in <- theta_in exp(j a phi_n)
(a direction of ascent: the slope is sum_n |g_n| phi_n sin(phi_n) >= 0), with the same backtracking: the step of
`beamforming.unfolded_layers.align` (a = 1) made monotone. Each element moves by its own angle rather than in proportion
to |g_n|, which preconditions the many weak elements of a large surface (docs/model.md, "Large surfaces").

On the CPU by default (`method.compiled`), each draw and restart alone by the compiled ascent
(`beamforming.manifold_compiled`: the same steps in closed form, numba, the draws spread over torch's thread
count), so that a draw's result is the same to the bit in any batch; with `method.compiled=false` or on a GPU,
batched over realizations x restarts in torch (the reference, equal to 1e-9 over the first iterations in
complex128: tests/test_manifold_compiled.py). Restart 0 starts from spectral phases: RIS by RIS,
the principal eigenvector of the homogenised total channel gain sum_k ||h_k||^2 = z^H Psi z + 2 Re(b^H z) + const,

    Psi = (D^H D) ⊙ conj(U U^H),   b_n = sum_k conj(D_kn) (c U^H)_kn,   P = [[Psi, b], [b^H, 0]]

(`ristool.beamforming.spectral`: the rank-one counterpart of Wu & Zhang's SDR, exact for one user up to the
relaxation gap), or from a previous decision's phases (`start=`, a moving evaluation's warm start). Restart 1
starts from the phases `method=random` draws with the same seed, later restarts from
further random draws. The best of every restart's final point (with its WMMSE or a ZF water-filling precoder) and
of the random start with ZF water-filling is returned, so the result is never below `method=random`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import torch

from ristool.beamforming.precoding import INSEPARABLE, best_closed_form_precoder, keep_better_precoder, rzf_precoder
from ristool.beamforming.spectral import spectral_phases
from ristool.beamforming.wmmse import wmmse
from ristool.channels.channel_set import Channels
from ristool.config.schema import ManifoldConfig
from ristool.errors import RistoolError
from ristool.methods.base import Solution, realization_generators, runs_compiled
from ristool.methods.random import random_phases
from ristool.system_model import affine_channel, effective_channel, ris_linear_form, sum_rate

if TYPE_CHECKING:
    from ristool.beamforming.compiled_chain import Chain
    from ristool.beamforming.manifold_compiled import Outputs, Settings, Starts

ARMIJO = 1e-4
BACKTRACKS = 8


def _rate_of_phase(
    c: torch.Tensor, D: torch.Tensor, U: torch.Tensor, theta: torch.Tensor, F: torch.Tensor, noise_w: float
) -> torch.Tensor:
    """C [R] at h = c + (D ⊙ theta) U (c [R, K, M], D [R, K, N], U [R, N, M], theta [R, N]) with F [R, M, K]."""
    return sum_rate(affine_channel(c, D, U, theta), F, noise_w)


def riemannian_ascent(
    c: torch.Tensor,
    D: torch.Tensor,
    U: torch.Tensor,
    theta: torch.Tensor,
    F: torch.Tensor,
    noise_w: float,
    steps: int,
    step_size: torch.Tensor,
    aligned: bool = False,
) -> tuple[torch.Tensor, torch.Tensor]:
    """`steps` monotone gradient steps on one RIS's phases theta [R, N]; returns (theta, step_size [R, 1]).

    `step_size` is in radians of the largest per-element move and adapts per realization (doubled after an
    accepted step, halved on each backtrack). `aligned`: each element turns towards its gradient by its own angle
    (at most all the way), not along the tangent."""
    for _ in range(steps):
        leaf = theta.detach().requires_grad_(True)
        rate = _rate_of_phase(c, D, U, leaf, F, noise_w)
        (gradient,) = torch.autograd.grad(rate.sum(), leaf)
        with torch.no_grad():
            if aligned:
                direction = torch.angle(gradient * theta.conj())  # phi [R, N], rad
                slope = (gradient.abs() * direction * torch.sin(direction)).sum(-1, keepdim=True)
            else:
                direction = gradient - (gradient * theta.conj()).real * theta  # the tangent xi
                slope = direction.abs().square().sum(-1, keepdim=True)
            largest = direction.abs().amax(-1, keepdim=True).clamp_min(1e-30)
            accepted = torch.zeros_like(step_size, dtype=torch.bool)
            new_theta = theta
            alpha = step_size
            for _ in range(BACKTRACKS):
                a = alpha / largest
                if aligned:
                    a = a.clamp_max(1.0)
                    trial = theta * torch.polar(torch.ones_like(direction), a * direction)
                else:
                    trial = theta + a * direction
                    trial = trial / trial.abs()
                trial_rate = _rate_of_phase(c, D, U, trial, F, noise_w).unsqueeze(-1)
                ok = (trial_rate >= rate.detach().unsqueeze(-1) + ARMIJO * a * slope) & ~accepted
                new_theta = torch.where(ok, trial, new_theta)
                step_size = torch.where(ok, (2 * alpha).clamp_max(3.0), step_size)
                accepted = accepted | ok
                if bool(accepted.all()):
                    break
                alpha = torch.where(accepted, alpha, alpha / 2)
            step_size = torch.where(accepted, step_size, alpha.clamp_min(1e-6))
            theta = new_theta
    return theta.detach(), step_size


def _stopped_held(
    active: torch.Tensor,
    before: tuple[torch.Tensor, list[torch.Tensor], torch.Tensor],
    after: tuple[torch.Tensor, list[torch.Tensor], torch.Tensor],
) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor]:
    """(F, thetas, h) of an iteration, each row that had stopped (`active` [R S] false) held at its value before:
    a realization and restart that has converged is left where it stopped, whatever the others in its batch do."""
    F0, thetas0, h0 = before
    F1, thetas1, h1 = after
    on = active.to(F1.device)
    return (
        torch.where(on[:, None, None], F1, F0),
        [torch.where(on[:, None], t1, t0) for t0, t1 in zip(thetas0, thetas1, strict=True)],
        torch.where(on[:, None, None], h1, h0),
    )


def _repeat(channels: Channels, times: int) -> Channels:
    """The channels stacked `times` times along the realization axis (restart s of realization r at s R + r)."""

    return channels.map(lambda x: x.repeat((times,) + (1,) * (x.ndim - 1)))


def solve_manifold(
    cfg: ManifoldConfig, channels: Channels, generator: torch.Generator, start: Solution | None = None
) -> Solution:
    """The ascent from every restart's phases; `start` (a previous decision, a warm start) replaces restart 0's
    spectral phases by its phases and restart 0's first precoder by its F, with `warm_restarts` restarts of
    `warm_iterations` iterations where set. On the CPU by the compiled ascent (`method.compiled`, each draw alone on
    every core), else (or with method.compiled=false) batched in torch."""
    check_start(channels, start)
    if start is not None:
        cfg = warm_config(cfg)
    drawn = drawn_phases(cfg.restarts, channels, generator)
    if runs_compiled(cfg.compiled, channels):
        return compiled_solution(cfg, channels, drawn, start)
    return batched_solution(cfg, channels, drawn, start)


def warm_config(cfg: ManifoldConfig) -> ManifoldConfig:
    """The keys of a warm-started decision: `warm_restarts` and `warm_iterations` in place of `restarts` and
    `max_iterations` where set."""
    restarts = cfg.restarts if cfg.warm_restarts is None else cfg.warm_restarts
    iterations = cfg.max_iterations if cfg.warm_iterations is None else cfg.warm_iterations
    return replace(cfg, restarts=restarts, max_iterations=iterations)


def drawn_phases(restarts: int, channels: Channels, generator: torch.Generator) -> list[list[torch.Tensor]]:
    """The random starts of restarts 1.. (at least one: method=random's, also the floor), realization r's from its
    own stream (`realization_generators`): draw s is the same whatever the count of restarts after it."""
    generators = realization_generators(generator, channels)
    elements = [h.shape[1] for h in channels.H]
    return [random_phases(generators, elements, channels.W) for _ in range(max(restarts, 2) - 1)]


def check_start(channels: Channels, start: Solution | None) -> None:
    """A warm start must be a decision on these channels: F [R, M, K] and thetas[i] [R, N_i]."""
    if start is None:
        return
    R, K, M = channels.shape
    expected = [(R, M, K), *[(R, h.shape[1]) for h in channels.H]]
    got = [tuple(start.F.shape), *[tuple(t.shape) for t in start.thetas]]
    if got != expected:
        raise RistoolError(f"manifold's warm start (start=): expected F and thetas of shapes {expected}, got {got}")


def compiled_problem(
    cfg: ManifoldConfig,
    channels: Channels,
    drawn: list[list[torch.Tensor]],
    start: Solution | None,
    kinds: np.ndarray | None = None,
) -> tuple[Chain, Settings, Starts]:
    """The compiled ascent's inputs (`beamforming.manifold_compiled`): the chain in units of the noise, the keys
    and every restart's start; `kinds`: how each restart starts (`Starts.kinds`; None: manifold's, spectral or
    the warm start first, then the random draws). Without `start`, slot 0 holds theta = 1 and F = 0, for a caller
    that writes a draw's warm start there before solving it."""
    from ristool.beamforming.compiled_chain import chain_of  # numba imported by a process that solves
    from ristool.beamforming.manifold_compiled import SPECTRAL, WARM, Settings, Starts, start_kinds

    R, K, M = channels.shape
    dtype = channels.W.numpy().dtype
    chain = chain_of(
        channels.W.numpy(),
        [h.numpy() for h in channels.H],
        [None if g is None else g.numpy() for g in channels.G],
        channels.noise_w,
    )
    S = max(1, cfg.restarts)
    first = [torch.ones_like(t) for t in drawn[0]] if start is None else [t.cpu() for t in start.thetas]
    slots = [first, *drawn]  # slot 0 the warm start's phases, 1.. the random draws (`Starts`)
    thetas = tuple(
        np.ascontiguousarray(torch.stack([slot[i] for slot in slots], 1).numpy(), dtype) for i in range(channels.hop)
    )
    F0 = np.zeros((R, M, K)) if start is None else start.F.cpu().numpy()
    settings = Settings(
        pt_w=channels.pt_w,
        restarts=S,
        max_iterations=cfg.max_iterations,
        tolerance=cfg.tolerance,
        phase_steps=cfg.phase_steps,
        wmmse_steps=cfg.wmmse_steps,
        step_rad=cfg.step_rad,
        aligned=cfg.phase_step.value == "aligned",
    )
    if kinds is None:
        kinds = start_kinds(S, SPECTRAL if start is None else WARM)
    return chain, settings, Starts(thetas=thetas, F=np.ascontiguousarray(F0, dtype), kinds=kinds)


def compiled_outputs(
    cfg: ManifoldConfig,
    channels: Channels,
    drawn: list[list[torch.Tensor]],
    start: Solution | None,
    kinds: np.ndarray | None = None,
) -> Outputs:
    """The compiled ascent's outputs (`beamforming.manifold_compiled.Outputs`: the kept point, every restart's
    final rate and the floor's) on `compiled_problem`'s inputs, each draw alone, over torch's thread count of
    workers (one under `timing.one_thread`)."""
    from ristool.beamforming.manifold_compiled import solve_draws

    try:
        return solve_draws(*compiled_problem(cfg, channels, drawn, start, kinds), torch.get_num_threads())
    except (ValueError, np.linalg.LinAlgError):
        raise RistoolError(INSEPARABLE) from None


def compiled_solution(
    cfg: ManifoldConfig,
    channels: Channels,
    drawn: list[list[torch.Tensor]],
    start: Solution | None,
    kinds: np.ndarray | None = None,
) -> Solution:
    """`solve_manifold` by the compiled ascent (`compiled_outputs`), as a Solution."""
    out = compiled_outputs(cfg, channels, drawn, start, kinds)
    length = int(out.lengths.max())
    return Solution(
        F=torch.from_numpy(out.F),
        thetas=[torch.from_numpy(t) for t in out.thetas],
        history=torch.from_numpy(out.history[:, :length]).to(channels.W.real.dtype),
        extras={"iterations": out.iterations.astype(float)},
    )


def restart_rates(cfg: ManifoldConfig, channels: Channels, generator: torch.Generator) -> np.ndarray:
    """The rate every restart of `solve_manifold` ends at, compiled, [R, S + 1]: restart 0 (spectral), 1
    (method=random's phases), 2.. (further draws), and last the floor (method=random's phases with the better
    closed form). Restart s's draw is the same for any S > s, so the best of the first S' columns (and the floor)
    is what `method.restarts=S'` returns."""
    out = compiled_outputs(cfg, channels, drawn_phases(cfg.restarts, channels, generator), None)
    return np.concatenate([out.restart_rates, out.floor_rates[:, None]], 1)


def batched_solution(
    cfg: ManifoldConfig, channels: Channels, drawn: list[list[torch.Tensor]], start: Solution | None
) -> Solution:
    """`solve_manifold` batched over realizations x restarts in torch (the reference, and a GPU's path)."""
    R, K, M = channels.shape
    S = max(1, cfg.restarts)
    batch = _repeat(channels, S)
    pt_w, noise_w = channels.pt_w, channels.noise_w
    elements = [h.shape[1] for h in channels.H]
    inits = [spectral_phases(channels, drawn[0]) if start is None else [t.to(drawn[0][0]) for t in start.thetas]]
    inits += drawn[: S - 1]  # restart 1 from method=random's phases, restarts 2..S-1 from further draws
    floor = drawn[0]  # method=random's phases
    thetas = [torch.cat([init[i] for init in inits]) for i in range(len(elements))]

    h = effective_channel(batch.W, batch.H, batch.G, thetas)
    F = rzf_precoder(h, pt_w, noise_w)
    if start is not None:
        F = torch.cat([start.F.to(F), F[R:]])
    steps = [
        torch.full((R * S, 1), cfg.step_rad, dtype=channels.W.real.dtype, device=channels.W.device) for _ in elements
    ]
    history = [sum_rate(h, F, noise_w)]
    iterations = torch.zeros(R * S, dtype=torch.long)
    active = torch.ones(R * S, dtype=torch.bool, device=channels.W.device)
    for _ in range(cfg.max_iterations):
        before = (F, list(thetas), h)
        F = wmmse(h, F, pt_w, noise_w, cfg.wmmse_steps)
        for i in range(len(elements)):
            c, D, U = ris_linear_form(batch.W, batch.H, batch.G, thetas, i, h)
            thetas[i], steps[i] = riemannian_ascent(
                c, D, U, thetas[i], F, noise_w, cfg.phase_steps, steps[i], cfg.phase_step.value == "aligned"
            )
            h = affine_channel(c, D, U, thetas[i])
        F, thetas, h = _stopped_held(active, before, (F, thetas, h))
        rate = torch.where(active, sum_rate(h, F, noise_w), history[-1])
        gain = rate - history[-1]
        history.append(rate)
        iterations += active.cpu().long()
        active = active & (gain > cfg.tolerance * history[-2].abs().clamp_min(1e-12))
        if not bool(active.any()):
            break

    h = effective_channel(batch.W, batch.H, batch.G, thetas)  # afresh: h was updated RIS by RIS in the loop
    F = keep_better_precoder(h, F, pt_w, noise_w)
    rate = sum_rate(h, F, noise_w)
    # the random start with ZF water-filling, so that manifold is never below method=random
    h0 = effective_channel(channels.W, channels.H, channels.G, floor)
    F0 = best_closed_form_precoder(h0, pt_w, noise_w)
    rate0 = sum_rate(h0, F0, noise_w)

    rate_rs = rate.reshape(S, R)
    best = rate_rs.argmax(0)  # restart with the highest rate, per realization
    pick = best * R + torch.arange(R, device=best.device)
    F_best, thetas_best = F[pick], [t[pick] for t in thetas]
    use_start = (rate0 > rate_rs.max(0).values)[:, None]
    F_best = torch.where(use_start[..., None], F0, F_best)
    thetas_best = [torch.where(use_start, s, t) for s, t in zip(floor, thetas_best, strict=True)]
    trace = torch.stack(history, -1)[pick]
    return Solution(
        F=F_best,
        thetas=thetas_best,
        history=trace,
        extras={"iterations": iterations[pick.cpu()].numpy().astype(float)},
    )
