r"""DDPG (Lillicrap et al. 2016) as Algorithm 1 uses it: one minibatch update per environment step.

    critic:  y = r + gamma Q'(s', mu'(s')),   minimise (Q(s, a) - y)^2 over a minibatch of W transitions
    actor:   maximise Q(s, mu(s))
    targets: theta' <- tau theta + (1 - tau) theta' every U steps

Episodes end by truncation after T steps, not by a terminal state, so y always bootstraps. Exploration adds
Gaussian noise (std `noise_std`) to the actor's whitened action and projects it back onto the constraints.
All randomness comes from one CPU torch.Generator, so a run is reproducible on the CPU and resumable.

The critics are one list of N (Table I: N = 1), as Stable-Baselines3's `ContinuousCritic`: each regresses on
y = r + gamma min_n Q'_n(s', mu'(s')), the actor ascends Q_1.

Options beyond Table I (all off by default; docs/model.md "Beyond Table I"), from TD3 (Fujimoto et al. 2018):
    twin_critics      N = 2: y = r + gamma min(Q'_1, Q'_2)(s', mu'(s') + eps)
    target_noise_std  eps = clip(N(0, sigma^2), -c, c) on the target action, then projected
    policy_delay      the actor and the targets update every d-th critic update
and `fresh()`, which replaces networks, optimisers and buffer by new ones (method.fresh_per_episode).
"""

from __future__ import annotations

import copy

import torch
from torch import nn

from ristool.config.schema import DdpgConfig
from ristool.rl.buffer import ReplayBuffer
from ristool.rl.networks import Actor, Critic
from ristool.rl.spaces import Layout, project


def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """theta' <- (1 - tau) theta' + tau theta for every parameter; buffers (batch-norm statistics) copied."""
    with torch.no_grad():
        targets: list[torch.Tensor] = list(target.parameters())
        sources: list[torch.Tensor] = list(source.parameters())
        torch._foreach_lerp_(targets, sources, tau)  # one pass over the weights: t + tau (s - t)
        for t, s in zip(target.buffers(), source.buffers(), strict=True):
            t.copy_(s)


def critic_total(cfg: DdpgConfig) -> int:
    """N, the critics of the agent: two with TD3's twin critics, else one."""
    return 2 if cfg.twin_critics else 1


def critic_count(state: dict) -> int:
    """The critics a saved agent state holds (either layout of `upgraded_state`)."""
    if "critics" in state:
        return len({key.split(".")[0] for key in state["critics"]})
    return 2 if "critic2" in state else 1


def upgraded_state(state: dict) -> dict:
    """An agent state saved before the critics were one list ("critic", "critic2", each with its target and
    optimiser) in today's layout ("critics", "critics_target", one "critic_optim" over all critics' parameters,
    in list order); today's states pass unchanged."""
    if "critics" in state:
        return state
    names = ["critic", "critic2"][: critic_count(state)]
    out = {key: value for key, value in state.items() if not key.startswith("critic")}
    for suffix in ("", "_target"):
        out[f"critics{suffix}"] = {
            f"{n}.{key}": value for n, name in enumerate(names) for key, value in state[name + suffix].items()
        }
    optimisers = [state[f"{name}_optim"] for name in names]
    merged: dict = {"state": {}, "param_groups": [dict(optimisers[0]["param_groups"][0], params=[])]}
    offset = 0
    for optimiser in optimisers:
        (group,) = optimiser["param_groups"]
        merged["param_groups"][0]["params"] += [offset + p for p in group["params"]]
        merged["state"].update({offset + p: value for p, value in optimiser["state"].items()})
        offset += len(group["params"])
    out["critic_optim"] = merged
    return out


class DdpgAgent:
    def __init__(
        self,
        cfg: DdpgConfig,
        layout: Layout,
        steps_per_episode: int,
        parallel: int,
        device: torch.device,
        generator: torch.Generator,
    ) -> None:
        self.cfg, self.layout, self.device, self.generator = cfg, layout, device, generator
        self.steps_per_episode, self.parallel = steps_per_episode, parallel
        self.fresh()
        self.noise_std = cfg.noise_std

    def fresh(self) -> None:
        """New networks, optimisers and an empty replay buffer (the generator and noise schedule go on)."""
        cfg, layout, device = self.cfg, self.layout, self.device
        init = torch.Generator().manual_seed(int(torch.randint(0, 2**62, (1,), generator=self.generator)))
        self.actor = Actor(layout, cfg.hidden, init, cfg.residual_scale, cfg.actor_zero_init).to(device)
        critics = (Critic(layout, cfg.hidden, init, cfg.critic_activation.value) for _ in range(critic_total(cfg)))
        self.critics = nn.ModuleList(critics).to(device)
        self.actor_target = copy.deepcopy(self.actor).eval()
        self.critics_target = copy.deepcopy(self.critics).eval()
        decay = cfg.decay if cfg.decay_mode.value == "weight_decay" else 0.0
        # fused: one kernel per step over all parameters, on the CPU and CUDA
        actor_params: list[dict] = [{"params": list(self.actor.parameters())}]
        if cfg.actor_zero_init and not cfg.anchor_decay:  # the anchored bias keeps its scale (anchor_scale)
            bias = self.actor.last.bias
            actor_params = [
                {"params": [p for p in self.actor.parameters() if p is not bias]},
                {"params": [bias], "weight_decay": 0.0},
            ]
        self.actor_optim = torch.optim.Adam(actor_params, lr=cfg.actor_lr, weight_decay=decay, fused=True)
        self.critic_optim = torch.optim.Adam(
            self.critics.parameters(), lr=cfg.critic_lr, weight_decay=decay, fused=True
        )
        self.buffer = ReplayBuffer(
            cfg.buffer_size, layout.action_dim, layout.channel_dim, self.steps_per_episode, self.parallel, device
        )
        self.updates = 0

    def anchor(self, action: torch.Tensor) -> None:
        """With actor_zero_init and absolute actions: the actor's (and its target's) last layer bias becomes
        c `action` [D_a] (or [1, D_a]), c = anchor_scale, so that mu(s) = project(bias) = that action until it
        learns. The projection divides by c: an Adam step of about actor_lr turns a phase by about actor_lr / c."""
        with torch.no_grad():
            for actor in (self.actor, self.actor_target):
                actor.last.bias.copy_(self.cfg.anchor_scale * action.reshape(-1))

    def ready(self) -> bool:
        """Enough transitions for a minibatch update (Algorithm 1 starts updating after the warm-up)."""
        return self.buffer.size >= max(self.cfg.warmup, self.cfg.batch_size)

    def act(self, previous: torch.Tensor, features: torch.Tensor, explore: bool) -> torch.Tensor:
        """Actions [P, D_a] for states (previous [P, D_a], features [P, D_ch])."""
        self.actor.eval()
        with torch.no_grad():
            action = self.actor(previous, features, torch.arange(previous.shape[0], device=previous.device))
            if explore and self.noise_std > 0:
                noise = torch.randn(action.shape, generator=self.generator).to(action.device)
                action = project(action + self.noise_std * noise, self.layout)
        return action

    def update(self) -> tuple[torch.Tensor, torch.Tensor]:
        """One minibatch update of critic and actor (and the targets every U updates); returns the losses as
        0-d tensors on the device (reading them is left to the caller, so a step never waits for a GPU)."""
        cfg = self.cfg
        previous, action, reward, features, index = self.buffer.sample(cfg.batch_size, self.generator)
        with torch.no_grad():
            next_action = self.actor_target(action, features, index)
            if cfg.target_noise_std > 0:
                noise = torch.randn(next_action.shape, generator=self.generator).to(next_action.device)
                noise = (cfg.target_noise_std * noise).clamp(-cfg.target_noise_clip, cfg.target_noise_clip)
                next_action = project(next_action + noise, self.layout)
            values = [critic(action, features, index, next_action) for critic in self.critics_target]
            target = reward + cfg.gamma * torch.stack(values).amin(0)
        self.critics.train()
        losses = [(critic(previous, features, index, action) - target).square().mean() for critic in self.critics]
        self.critic_optim.zero_grad(set_to_none=True)
        torch.stack(losses).sum().backward()  # each critic's gradient is its own loss's
        self.critic_optim.step()

        self.updates += 1
        actor_loss = torch.zeros((), device=losses[0].device)
        if self.updates % cfg.policy_delay == 0:
            critic = self.critics[0]
            self.actor.train()
            critic.eval()
            critic.requires_grad_(False)  # the actor's gradient flows through Q_1; Q_1's own gradient is not needed
            actor_loss = -critic(previous, features, index, self.actor(previous, features, index)).mean()
            self.actor_optim.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_optim.step()
            critic.requires_grad_(True)
            if (self.updates // cfg.policy_delay) % cfg.target_every == 0:
                soft_update(self.actor_target, self.actor, cfg.tau)
                soft_update(self.critics_target, self.critics, cfg.tau)
        return losses[0].detach(), actor_loss.detach()

    def end_episode(self) -> None:
        """Per-episode schedules: exploration noise decay and, with decay_mode=per_episode, learning-rate decay."""
        self.noise_std *= self.cfg.noise_decay
        if self.cfg.decay_mode.value == "per_episode":
            for optim in (self.actor_optim, self.critic_optim):
                for group in optim.param_groups:
                    group["lr"] *= 1 - self.cfg.decay

    NETWORKS = ("actor", "critics", "actor_target", "critics_target")
    OPTIMISERS = ("actor_optim", "critic_optim")

    def networks_state(self) -> dict[str, object]:
        return {name: getattr(self, name).state_dict() for name in self.NETWORKS}

    def state_dict(self) -> dict[str, object]:
        return {
            **self.networks_state(),
            **{name: getattr(self, name).state_dict() for name in self.OPTIMISERS},
            "buffer": self.buffer.state_dict(),
            "generator": self.generator.get_state(),
            "noise_std": self.noise_std,
            "updates": self.updates,
        }

    def load_networks(self, state: dict) -> None:
        state = upgraded_state(state)
        for name in self.NETWORKS:
            getattr(self, name).load_state_dict(state[name])

    def load_state_dict(self, state: dict) -> None:
        state = upgraded_state(state)
        self.load_networks(state)
        for name in self.OPTIMISERS:
            getattr(self, name).load_state_dict(state[name])
        self.buffer.load_state_dict(state["buffer"])
        self.generator.set_state(state["generator"])
        self.noise_std = float(state["noise_std"])
        self.updates = int(state["updates"])
