r"""The beamforming environment: one episode is one channel realization (Algorithm 1).

`BatchedEnv` steps P episodes at once in torch (CPU or CUDA). `RisBeamformingEnv` is the gymnasium.Env of one
episode built on it. The reward of action a_t on channel h is the sum rate

    r_t = sum_k log2(1 + rho_k(F_t, Phi_t)) - penalty ||a_t - a_(t-1)||^2 / D_a

(the paper's beam-change penalty is undefined there; here a configurable weight on the change of the whitened
action, 0 by default). The first action of an episode is the paper's SVD-based or max-min SINR initialisation.

With a phases-only layout (method.precoder = zf | wmmse) F is not in the action but a closed form of its phases:
F = ZF with water-filling on h(theta) (regularised ZF when K > M), then `wmmse_steps` WMMSE updates for wmmse.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import torch

from ristool.beamforming.precoding import closed_form_precoder, rzf_precoder, zf_directions
from ristool.beamforming.wmmse import wmmse
from ristool.channels.channel_set import Channels
from ristool.config.schema import DdpgConfig
from ristool.rl.spaces import Layout, action_to_solution, channel_features, project, solution_to_action
from ristool.system_model import effective_channel, sum_rate


def initial_action(channels: Channels, layout: Layout, method: str, generator: torch.Generator) -> torch.Tensor:
    """[P, D_a] first actions with every RIS at theta = 1:
    svd    : F = sqrt(P_t / K) [v_1 .. v_K], the K leading right singular vectors of h;
    maxmin : ZF directions with p_k proportional to 1 / g_k, which equalises (so maximises the minimum of) the
             SINRs (regularised ZF when K > M);
    random : random F scaled to P_t and random phases."""
    P, K, M = channels.shape
    dtype, device = channels.W.dtype, channels.W.device
    if method == "random":
        raw = torch.randn((P, layout.action_dim), generator=generator).to(device)
        return project(raw, layout)
    ones = [torch.ones((P, n), dtype=dtype, device=device) for n in layout.elements]
    if layout.phases_only:  # F is the closed form's: every theta = 1 whatever `method`
        return solution_to_action(None, ones, channels.pt_w)
    h = effective_channel(channels.W, channels.H, channels.G, ones)
    if method == "maxmin" and K <= M:
        U, gains = zf_directions(h)
        weights = 1.0 / gains
        powers = channels.pt_w * weights / weights.sum(-1, keepdim=True)
        F = U * powers.sqrt().to(U.dtype).unsqueeze(-2)
    elif method == "maxmin":
        F = rzf_precoder(h, channels.pt_w, channels.noise_w)
    else:
        V = torch.linalg.svd(h).Vh.mH  # [P, M, M]
        F = V[..., : min(K, M)] * math.sqrt(channels.pt_w / K)
        if K > M:
            F = torch.cat([F, torch.zeros((P, M, K - M), dtype=dtype, device=device)], -1)
    return solution_to_action(F, ones, channels.pt_w)


def phases_precoder(h: torch.Tensor, pt_w: float, noise_w: float, precoder: str, wmmse_steps: int) -> torch.Tensor:
    """F [P, M, K] for effective channels h [P, K, M]: `closed_form_precoder` (ZF + water-filling, regularised ZF
    when K > M), then `wmmse_steps` WMMSE updates if precoder == "wmmse"; tr(F F^H) <= P_t."""
    F = closed_form_precoder(h, pt_w, noise_w)
    return wmmse(h, F, pt_w, noise_w, wmmse_steps) if precoder == "wmmse" else F


class BatchedEnv:
    """P episodes at once: `features` [P, D_ch] constant, rewards of actions [P, D_a].

    precoder: "actor" (F in the action, Table I) or "zf" / "wmmse" (the action holds only the phases)."""

    def __init__(
        self,
        channels: Channels,
        penalty: float = 0.0,
        precoder: str = "actor",
        wmmse_steps: int = 0,
        channel_state: bool = True,
    ) -> None:
        self.channels = channels
        self.layout = Layout.of(channels, phases_only=precoder != "actor", channel_state=channel_state)
        features = channel_features(channels)
        self.features = features if channel_state else features[:, :0]
        self.penalty = penalty
        self.precoder, self.wmmse_steps = precoder, wmmse_steps

    def solution(self, action: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor]:
        """(F [P, M, K], thetas, effective channel h [P, K, M]) of actions [P, D_a]."""
        c = self.channels
        F, thetas = action_to_solution(action, self.layout, c.pt_w, c.W.dtype)
        h = effective_channel(c.W, c.H, c.G, thetas)
        if F is None:
            F = phases_precoder(h, c.pt_w, c.noise_w, self.precoder, self.wmmse_steps)
        return F, thetas, h

    def rate(self, action: torch.Tensor) -> torch.Tensor:
        F, _, h = self.solution(action)
        return sum_rate(h, F, self.channels.noise_w).to(action.dtype)

    def reward(self, action: torch.Tensor, previous: torch.Tensor) -> torch.Tensor:
        r = self.rate(action)
        if self.penalty:
            r = r - self.penalty * (action - previous).square().mean(-1)
        return r


def make_env(cfg: DdpgConfig, channels: Channels) -> BatchedEnv:
    """The environment `cfg` describes (its precoder, WMMSE steps, state and penalty) on `channels`."""
    return BatchedEnv(channels, cfg.penalty, cfg.precoder.value, cfg.wmmse_steps, cfg.channel_state)


class RisBeamformingEnv(gym.Env):
    """gymnasium.Env: one realization of `channels` per episode (drawn by `reset`), `steps` steps each.

    Observation: [previous action (D_a) | whitened channels (D_ch)]; action: D_a reals, projected onto the
    constraints (tr(F F^H) = P_t, |theta| = 1) before use."""

    metadata = {"render_modes": []}

    def __init__(self, channels: Channels, steps: int, penalty: float = 0.0, init: str = DdpgConfig.init.value) -> None:
        super().__init__()
        self.all_channels = channels
        self.layout = Layout.of(channels)
        self.steps = steps
        self.penalty = penalty
        self.init = init
        MK = self.layout.antennas * self.layout.users
        bound = np.concatenate([np.full(2 * MK, math.sqrt(MK)), np.ones(2 * sum(self.layout.elements))])
        self.action_space = gym.spaces.Box(-bound.astype(np.float32), bound.astype(np.float32), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.layout.state_dim,), dtype=np.float32)
        self._env: BatchedEnv | None = None
        self._previous = torch.zeros((1, self.layout.action_dim))
        self._t = 0

    def _observation(self) -> np.ndarray:
        assert self._env is not None
        return torch.cat([self._previous, self._env.features], -1)[0].numpy().astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        r = int(self.np_random.integers(self.all_channels.shape[0]))
        one = self.all_channels.realization(r)
        self._env = BatchedEnv(one, self.penalty)
        generator = torch.Generator().manual_seed(int(self.np_random.integers(2**31)))
        self._previous = initial_action(one, self.layout, self.init, generator).float()
        self._t = 0
        return self._observation(), {"realization": r}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        assert self._env is not None, "call reset() first"
        a = project(torch.as_tensor(np.asarray(action, dtype=np.float32))[None], self.layout)
        reward = float(self._env.reward(a, self._previous)[0])
        self._previous = a
        self._t += 1
        return (
            self._observation(),
            reward,
            False,
            self._t >= self.steps,
            {"sum_rate_bps_hz": float(self._env.rate(a)[0])},
        )
