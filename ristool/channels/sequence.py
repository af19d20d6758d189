r"""Users who move (`speed_m_s`): a draw as a sequence of channels at times t_n = n dt, n = 0..T-1.

What moves and what stays (docs/model.md, "Users who move"):
    - user k walks at speed v along a direction psi_k ~ U[0, 2 pi) in the horizontal plane, drawn per realization:
      p_k(t) = p_k + v t (cos psi_k, sin psi_k, 0);
    - the links that end at a user (W, every G_i) are re-evaluated at p_k(t): the LOS ray's direction, length and
      phase (plane or spherical wave), every NLOS ray's path through its fixed scattering point; each link's
      large-scale gain beta (path loss, absorption, clutter) is held at its drawn value (`motion.hold_gain`, the
      default: the setting's distance, which a slow method's walk of metres would otherwise leave), the link
      rescaled by sqrt(beta_0 / beta(t)), or follows the user (hold_gain=false);
    - their CN(0, 1) scatter (Rayleigh's whole channel, the Rician scatter) follows Clarke's model from its drawn
      value, each entry on its own (`motion.continued_fading`), with f_D = v / lambda;
    - the BS, the RISs and the links between them (H_i) stand still;
    - on a traced scene (`channel=raytraced`) the users' links are traced again at p_k(t) (`SystemDraw.retrace`):
      every path's length, angles and coefficient follow the walk through the scene; there is no scatter to fade.

Step 0 is the static draw itself (`draw_channels` with the same config, byte for byte), and at v = 0 every step
is step 0. The motion's random numbers (directions, then each link's Clarke angles and phases, link by link)
come from generators of their own, realization r's from (seed, r, MOTION_STREAM) (`channels.streams`), so that
they change nothing of the static draw and a realization walks alike whatever the other realizations.
A step's channels are computed when asked for (`at`), so a long sequence costs only the steps a job reads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ristool.channels.channel_set import ChannelSet
from ristool.channels.draw import draw_system, user_channels
from ristool.channels.motion import ClarkeProcess, continued_fading
from ristool.channels.nodes import LinkRandomness, Node, SystemDraw
from ristool.channels.streams import MOTION_STREAM, PerRealization
from ristool.config.schema import RootConfig
from ristool.errors import RistoolError
from ristool.physics.link_budget import wavelength_m


def sequence_steps(interval_ms: float, duration_ms: float) -> int:
    """T = floor(duration / dt) + 1 steps from t = 0 to the last step within `duration_ms`."""
    return int(math.floor(duration_ms / interval_ms + 1e-9)) + 1


@dataclass(frozen=True)
class ChannelSequence:
    """The channels of R realizations at t_n = n `interval_s`, n = 0..`steps`-1, for users moving at `speed_m_s`."""

    draw: SystemDraw
    speed_m_s: float
    interval_s: float
    steps: int
    directions: np.ndarray  # [R, K, 3] unit vectors
    fading: list[ClarkeProcess | None]  # per user link (`SystemDraw.user_links`): its scatter's process
    doppler_hz: float
    hold_gain: bool

    @property
    def static(self) -> ChannelSet:
        """Step 0: the static draw."""
        return self.draw.channel_set

    @property
    def times_s(self) -> np.ndarray:
        return np.arange(self.steps) * self.interval_s

    def at(self, step: int) -> ChannelSet:
        """The channels of every realization at step `step` (W, every G_i and the users' positions and gains
        moved; H_i as drawn), in the static draw's precision."""
        if not 0 <= step < self.steps:
            raise RistoolError(f"step {step}: expected 0..{self.steps - 1} of the sequence")
        if step == 0 or self.speed_m_s == 0:
            return self.static
        time_s = step * self.interval_s
        users = self.draw.users
        moved = Node(users.centres_m + self.speed_m_s * time_s * self.directions, users.offsets_m, users.gain)
        randomness: list[LinkRandomness | None] = []
        for link, process in zip(self.draw.user_links, self.fading, strict=True):
            if link is None or process is None or link.randomness.scatter is None:
                randomness.append(None)
                continue
            scatter = continued_fading(link.randomness.scatter, process, self.doppler_hz, time_s)
            randomness.append(replace(link.randomness, scatter=scatter))
        if self.draw.retrace is not None:
            W, G, gains = self.draw.retrace(moved)
        else:
            W, G, gains = user_channels(
                self.draw.user_links, moved, self.draw.propagation, self.draw.clutter_db_per_m, randomness
            )
        static = self.static
        if self.hold_gain:
            W = W * held_scale(static.extras["gain_W"], gains["gain_W"])
            G = [
                g if g is None else g * held_scale(static.extras[f"gain_G{i}"], gains[f"gain_G{i}"])
                for i, g in enumerate(G, 1)
            ]
            gains = {name: static.extras[name] for name in gains}
        dtype = static.W.dtype
        extras = {**static.extras, "user_positions_m": moved.centres_m, **gains}
        return replace(
            static,
            W=W.astype(dtype),
            G=[None if g is None else g.astype(dtype) for g in G],
            extras=extras,
        )


def held_scale(drawn: np.ndarray, moved: np.ndarray) -> np.ndarray:
    """sqrt(beta_0 / beta(t)) [R, K, 1] per user link (1 where a RIS serves no user: both gains 0)."""
    ratio = np.divide(drawn, moved, out=np.ones_like(drawn, dtype=float), where=moved > 0)
    return np.sqrt(ratio)[..., None]


def draw_sequence(cfg: RootConfig, realizations: int | None = None) -> ChannelSequence:
    """The moving sequence of the configured system (`cfg.speed_m_s`, `cfg.motion`): step 0 is `draw_channels`'s
    draw with the same arguments (realizations `profile.first_realization` onwards); realization r's motion from
    (seed, r, MOTION_STREAM)."""
    if cfg.speed_m_s is None:
        raise RistoolError("speed_m_s: expected a speed in m/s for a moving sequence, got None")
    motion = cfg.motion
    draw = draw_system(cfg, realizations)
    R, K = draw.users.centres_m.shape[:2]
    rng = PerRealization.of(cfg.seed, draw.channel_set.first, R, MOTION_STREAM)
    psi = rng.uniform(0.0, 2.0 * math.pi, (R, K))
    directions = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=-1)
    doppler_hz = cfg.speed_m_s / wavelength_m(cfg.system.frequency_hz)
    fading = [
        None
        if link is None or link.randomness.scatter is None
        else ClarkeProcess.draw(rng, link.randomness.scatter.shape, doppler_hz, motion.paths)
        for link in draw.user_links
    ]
    return ChannelSequence(
        draw=draw,
        speed_m_s=cfg.speed_m_s,
        interval_s=motion.interval_ms * 1e-3,
        steps=sequence_steps(motion.interval_ms, motion.duration_ms),
        directions=directions,
        fading=fading,
        doppler_hz=doppler_hz,
        hold_gain=motion.hold_gain,
    )
