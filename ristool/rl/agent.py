r"""DDPG (Lillicrap et al. 2016) as Algorithm 1 uses it: one minibatch update per environment step.

    critic:  y = r + gamma Q'(s', mu'(s')),   minimise (Q(s, a) - y)^2 over a minibatch of W transitions
    actor:   maximise Q(s, mu(s))
    targets: theta' <- tau theta + (1 - tau) theta' every U steps

Episodes end by truncation after T steps, not by a terminal state, so y always bootstraps. Exploration adds
Gaussian noise (std `noise_std`) to the actor's whitened action and projects it back onto the constraints.
All randomness comes from one CPU torch.Generator, so a run is reproducible on the CPU and resumable.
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
        torch.manual_seed(int(torch.randint(0, 2**62, (1,), generator=generator)))  # network initialisation
        self.actor = Actor(layout, cfg.hidden).to(device)
        self.critic = Critic(layout, cfg.hidden, cfg.critic_activation.value).to(device)
        self.actor_target = copy.deepcopy(self.actor).eval()
        self.critic_target = copy.deepcopy(self.critic).eval()
        decay = cfg.decay if cfg.decay_mode.value == "weight_decay" else 0.0
        # fused: one kernel per step over all parameters, on the CPU and CUDA
        self.actor_optim = torch.optim.Adam(self.actor.parameters(), lr=cfg.actor_lr, weight_decay=decay, fused=True)
        self.critic_optim = torch.optim.Adam(self.critic.parameters(), lr=cfg.critic_lr, weight_decay=decay, fused=True)
        self.buffer = ReplayBuffer(
            cfg.buffer_size, layout.action_dim, layout.channel_dim, steps_per_episode, parallel, device
        )
        self.noise_std = cfg.noise_std
        self.updates = 0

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
        previous, action, reward, channels, index = self.buffer.sample(cfg.batch_size, self.generator)
        with torch.no_grad():
            next_action = self.actor_target(action, channels, index)
            target = reward + cfg.gamma * self.critic_target(action, channels, index, next_action)
        self.critic.train()
        critic_loss = (self.critic(previous, channels, index, action) - target).square().mean()
        self.critic_optim.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_optim.step()

        self.actor.train()
        self.critic.eval()
        self.critic.requires_grad_(False)  # the actor's gradient flows through Q; Q's own gradient is not needed
        actor_loss = -self.critic(previous, channels, index, self.actor(previous, channels, index)).mean()
        self.actor_optim.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_optim.step()
        self.critic.requires_grad_(True)

        self.updates += 1
        if self.updates % cfg.target_every == 0:
            soft_update(self.actor_target, self.actor, cfg.tau)
            soft_update(self.critic_target, self.critic, cfg.tau)
        return critic_loss.detach(), actor_loss.detach()

    def end_episode(self) -> None:
        """Per-episode schedules: exploration noise decay and, with decay_mode=per_episode, learning-rate decay."""
        self.noise_std *= self.cfg.noise_decay
        if self.cfg.decay_mode.value == "per_episode":
            for optim in (self.actor_optim, self.critic_optim):
                for group in optim.param_groups:
                    group["lr"] *= 1 - self.cfg.decay

    def networks_state(self) -> dict[str, object]:
        return {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
        }

    def state_dict(self) -> dict[str, object]:
        return {
            **self.networks_state(),
            "actor_optim": self.actor_optim.state_dict(),
            "critic_optim": self.critic_optim.state_dict(),
            "buffer": self.buffer.state_dict(),
            "generator": self.generator.get_state(),
            "noise_std": self.noise_std,
            "updates": self.updates,
        }

    def load_networks(self, state: dict) -> None:
        for name in ("actor", "critic", "actor_target", "critic_target"):
            getattr(self, name).load_state_dict(state[name])

    def load_state_dict(self, state: dict) -> None:
        self.load_networks(state)
        self.actor_optim.load_state_dict(state["actor_optim"])
        self.critic_optim.load_state_dict(state["critic_optim"])
        self.buffer.load_state_dict(state["buffer"])
        self.generator.set_state(state["generator"])
        self.noise_std = float(state["noise_std"])
        self.updates = int(state["updates"])
