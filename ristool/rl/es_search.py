r"""The reward-only population learner (`method=es`): antithetic evolution strategies on the RIS angles.

R episodes (channels) are searched at once. The angles phi [R, D] (D = sum_i N_i, theta = exp(j phi)) move by

    eps_j ~ N(0, I_D),  j = 1..P/2,        a_(j, +-) = phi_t +- sigma eps_j          (P perturbed actions)
    z = (r - mean r) / std r  over the P rewards r(a) of each episode                 (fitness standardised)
    g_t = sum_j (z_(j,+) - z_(j,-)) eps_j / (P sigma)                                  (the ES gradient estimate)
    phi_(t+1) = Adam-ascent step of `lr_rad` along g_t

(Salimans et al., "Evolution Strategies as a Scalable Alternative to Reinforcement Learning", 2017). The search
sees only the reward r(a) of each action; F comes from the action's effective channel h(theta) (`precoder`):
ZF with water-filling, a few WMMSE steps from it, or `tracking`: WMMSE steps from the current phases' F (with a
small share of RZF mixed in), kept from step to step, so that F follows the search as manifold's F follows its
ascent. A step evaluates the current phases and the P perturbations in one batched call, P + 1 reward
evaluations. The best action evaluated (phases and its F) is the answer, so no episode ends below its start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from ristool.beamforming.precoding import best_closed_form_precoder, closed_form_precoder, rzf_precoder
from ristool.beamforming.spectral import spectral_phases
from ristool.beamforming.unfolded_layers import decide, neutral
from ristool.beamforming.wmmse import wmmse
from ristool.channels.channel_set import Channels
from ristool.config.schema import EsConfig, UnfoldedConfig
from ristool.rl.unfolded_training import Parameters, read_parameters
from ristool.system_model import effective_channels_of_actions, sum_rate


def angles_to_thetas(angles: torch.Tensor, elements: list[int], dtype: torch.dtype) -> list[torch.Tensor]:
    """theta_i = exp(j phi) [..., N_i] for angles [..., sum N_i]."""
    unit = torch.polar(torch.ones_like(angles), angles).to(dtype)
    return list(unit.split(elements, -1))


def action_precoder(
    h: torch.Tensor,
    F_start: torch.Tensor | None,
    pt_w: float,
    noise_w: float,
    precoder: str,
    wmmse_steps: int,
    refresh: float = 0.0,
) -> torch.Tensor:
    """F [B, M, K] for effective channels h [B, K, M]: zf: `closed_form_precoder`; wmmse: `wmmse_steps` WMMSE
    updates from it; tracking: `wmmse_steps` updates from

        sqrt(1 - refresh) F_start + sqrt(refresh) F_rzf(h)

    (F_start [B, M, K] the current phases' F; the RZF share lets a user whom F_start switched off come back, which
    WMMSE alone never does), or from `best_closed_form_precoder` where there is no F_start yet. tr(F F^H) <= P_t."""
    if precoder == "zf":
        return closed_form_precoder(h, pt_w, noise_w)
    if precoder == "wmmse":
        return wmmse(h, closed_form_precoder(h, pt_w, noise_w), pt_w, noise_w, wmmse_steps)
    if F_start is None:
        return wmmse(h, best_closed_form_precoder(h, pt_w, noise_w), pt_w, noise_w, wmmse_steps)
    if refresh > 0:
        F_start = math.sqrt(1 - refresh) * F_start + math.sqrt(refresh) * rzf_precoder(h, pt_w, noise_w)
    return wmmse(h, F_start, pt_w, noise_w, wmmse_steps)


def action_rates(
    channels: Channels,
    angles: torch.Tensor,
    F_start: torch.Tensor | None,
    precoder: str,
    wmmse_steps: int,
    refresh: float = 0.0,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Reward evaluations of Q actions per episode in one batched call: angles [R, Q, D], F_start [R, M, K] or
    None (shared by an episode's Q actions) -> (sum rates [R, Q] in bit/s/Hz, their F [R, Q, M, K])."""
    R, Q, _ = angles.shape
    _, K, M = channels.shape
    elements = [h.shape[1] for h in channels.H]
    thetas = angles_to_thetas(angles, elements, channels.W.dtype)
    h = effective_channels_of_actions(channels.W, channels.H, channels.G, thetas).reshape(R * Q, K, M)
    start = None if F_start is None else F_start.unsqueeze(1).expand(R, Q, M, K).reshape(R * Q, M, K)
    F = action_precoder(h, start, channels.pt_w, channels.noise_w, precoder, wmmse_steps, refresh)
    return sum_rate(h, F, channels.noise_w).reshape(R, Q), F.reshape(R, Q, M, K)


START_CANDIDATES = {
    "ones": ("ones",),
    "spectral": ("spectral",),
    "best": ("ones", "spectral"),
    "unfolded": ("unfolded",),
}
"""The starting points each `method.start` evaluates (one reward evaluation each), the better kept."""


def start_angles(
    channels: Channels, start: str, checkpoint: str | None = None
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Candidate starting angles [R, S, D] (`START_CANDIDATES`): theta = 1, the spectral closed form, both, or
    the unfolded policy's decision (with `checkpoint`'s coefficients; None: untrained, `UnfoldedConfig`'s
    defaults); and the F [R, M, K] the candidates are evaluated from: the policy's own, or None (each
    candidate's closed form)."""
    R = channels.shape[0]
    elements = [h.shape[1] for h in channels.H]
    ones = torch.zeros((R, sum(elements)), dtype=channels.W.real.dtype, device=channels.W.device)
    candidates = []
    F: torch.Tensor | None = None
    if "ones" in START_CANDIDATES[start]:
        candidates.append(ones)
    if "spectral" in START_CANDIDATES[start]:
        unit = [torch.ones((R, n), dtype=channels.W.dtype, device=channels.W.device) for n in elements]
        candidates.append(torch.cat(spectral_phases(channels, unit), -1).angle().to(ones.dtype))
    if "unfolded" in START_CANDIDATES[start]:
        if checkpoint:
            chosen = read_parameters(checkpoint)
        else:
            chosen = Parameters(neutral(UnfoldedConfig.layers), UnfoldedConfig.start_sweeps)
        c, sweeps = chosen.coefficients, chosen.start_sweeps  # numbers: nothing here is differentiated
        decision = decide(channels.W, channels.H, channels.G, channels.pt_w, channels.noise_w, c, sweeps)
        candidates.append(torch.cat(decision.thetas, -1).angle().to(ones.dtype))
        F = decision.F
    return torch.stack(candidates, 1), F


@dataclass
class PopulationSearch:
    """Where R episodes of the search stand: angles phi [R, D] and Adam's moments, the current phases' F
    [R, M, K], the best action evaluated (rate [R], angles, F), the start's rate [R] (learning off) and the reward
    evaluations spent per episode."""

    cfg: EsConfig
    channels: Channels
    angles: torch.Tensor
    optimiser: torch.optim.Adam
    F: torch.Tensor
    best_rate: torch.Tensor
    best_angles: torch.Tensor
    best_F: torch.Tensor
    initial_rate: torch.Tensor
    evaluations: int

    @classmethod
    def begin(cls, cfg: EsConfig, channels: Channels, previous: list[torch.Tensor] | None = None) -> PopulationSearch:
        """Evaluate the start's candidates (`cfg.start`, and `previous` decision's phases thetas[i] [R, N_i]
        where given) and begin from the best, per episode."""
        candidates, F_start = start_angles(channels, cfg.start.value, cfg.start_checkpoint)
        if previous is not None:
            warm = torch.cat([t.to(channels.W) for t in previous], -1).angle().to(candidates.dtype)
            candidates = torch.cat([candidates, warm.unsqueeze(1)], 1)
        rates, F = action_rates(channels, candidates, F_start, cfg.precoder.value, cfg.wmmse_steps, cfg.refresh)
        pick = rates.argmax(1)
        rows = torch.arange(candidates.shape[0], device=pick.device)
        angles = candidates[rows, pick].clone().requires_grad_(True)
        optimiser = torch.optim.Adam([angles], lr=cfg.lr_rad, maximize=True)
        rate, best_F = rates[rows, pick], F[rows, pick]
        return cls(
            cfg, channels, angles, optimiser, best_F, rate, angles.detach().clone(), best_F, rate, candidates.shape[1]
        )

    def evaluate_population(
        self, generator: torch.Generator | list[torch.Generator]
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """The current phases and P antithetic perturbations, evaluated in one batched call: (the ES gradient
        estimate g [R, D], the candidates' angles [R, P + 1, D], rates [R, P + 1], F [R, P + 1, M, K]); the
        current phases are candidate 0. The perturbations come from one generator for the batch, or from one a
        realization (a list of R: `methods.base.realization_generators`)."""
        cfg = self.cfg
        R, D = self.angles.shape
        half = cfg.population // 2
        if isinstance(generator, torch.Generator):
            eps = torch.randn((R, half, D), generator=generator, dtype=torch.float32)
        else:
            eps = torch.stack([torch.randn((half, D), generator=g, dtype=torch.float32) for g in generator])
        eps = eps.to(self.angles)
        centre = self.angles.detach().unsqueeze(1)
        candidates = torch.cat([centre, centre + cfg.sigma_rad * eps, centre - cfg.sigma_rad * eps], 1)
        rates, F = action_rates(self.channels, candidates, self.F, cfg.precoder.value, cfg.wmmse_steps, cfg.refresh)
        perturbed = rates[:, 1:]
        z = (perturbed - perturbed.mean(1, keepdim=True)) / perturbed.std(1, keepdim=True).clamp_min(1e-12)
        gradient = ((z[:, :half] - z[:, half:]).unsqueeze(-1) * eps).sum(1) / (2 * half * cfg.sigma_rad)
        return gradient, candidates, rates, F

    def step(self, generator: torch.Generator | list[torch.Generator]) -> torch.Tensor:
        """One ES step (P + 1 reward evaluations per episode); returns the rate [R] of the phases it started from."""
        gradient, candidates, rates, F = self.evaluate_population(generator)
        self.evaluations += candidates.shape[1]
        self._keep_best(candidates, rates, F)
        if self.cfg.precoder.value == "tracking":
            self.F = F[:, 0]
        self.angles.grad = gradient.to(self.angles.dtype)
        self.optimiser.step()
        return rates[:, 0]

    def _keep_best(self, candidates: torch.Tensor, rates: torch.Tensor, F: torch.Tensor) -> None:
        top, index = rates.max(1)
        rows = torch.arange(rates.shape[0], device=index.device)
        better = top > self.best_rate
        self.best_rate = torch.where(better, top, self.best_rate)
        self.best_angles = torch.where(better[:, None], candidates[rows, index], self.best_angles)
        self.best_F = torch.where(better[:, None, None], F[rows, index], self.best_F)

    def solution(self) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The best action evaluated: (F [R, M, K], [theta_i [R, N_i]])."""
        elements = [h.shape[1] for h in self.channels.H]
        return self.best_F, angles_to_thetas(self.best_angles, elements, self.channels.W.dtype)

    def state_dict(self) -> dict[str, object]:
        return {
            "angles": self.angles.detach().cpu(),
            "optimiser": self.optimiser.state_dict(),
            "F": self.F.cpu(),
            "best_rate": self.best_rate.cpu(),
            "best_angles": self.best_angles.cpu(),
            "best_F": self.best_F.cpu(),
            "initial_rate": self.initial_rate.cpu(),
            "evaluations": self.evaluations,
        }

    @classmethod
    def from_state(cls, cfg: EsConfig, channels: Channels, state: dict) -> PopulationSearch:
        device = channels.W.device
        angles = state["angles"].to(device).requires_grad_(True)
        optimiser = torch.optim.Adam([angles], lr=cfg.lr_rad, maximize=True)
        optimiser.load_state_dict(state["optimiser"])
        return cls(
            cfg,
            channels,
            angles,
            optimiser,
            state["F"].to(device),
            state["best_rate"].to(device),
            state["best_angles"].to(device),
            state["best_F"].to(device),
            state["initial_rate"].to(device),
            int(state["evaluations"]),
        )
