"""What a draw of the system holds, whatever its channel model: where its nodes stand (`system_nodes`, the
users drawn first from the draw's generator, `draw_rng`), the propagation, each user link's random numbers, and
the `ChannelSet` with its extras. `channels.draw` (the stochastic models) and `channels.raytraced` (the traced
one) build on it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from ristool.channels.channel_set import ChannelSet
from ristool.channels.geometry import last_ris_x_m, ris_positions_m, ula_offsets_m, upa_offsets_m, user_positions_m
from ristool.channels.streams import REALIZATION_STREAM, PerRealization, Rng
from ristool.config.schema import RootConfig
from ristool.physics.absorption import Atmosphere, absorption_coefficient_per_m
from ristool.physics.link_budget import db_to_linear, ris_element_gain, thermal_noise_w, wavelength_m


@dataclass(frozen=True)
class Node:
    """Transmitting or receiving end of links: centres [R, L, 3] (L nodes) and element offsets [N, 3]."""

    centres_m: np.ndarray
    offsets_m: np.ndarray
    gain: float


@dataclass(frozen=True)
class Propagation:
    frequency_hz: float
    absorption_per_m: float
    model: object  # RayleighConfig | LosConfig | MultirayConfig

    @property
    def wavelength_m(self) -> float:
        return wavelength_m(self.frequency_hz)


def propagation_of(cfg: RootConfig) -> Propagation:
    """The configured carrier, its molecular absorption (ITU-R P.676 in the configured atmosphere) and model."""
    s = cfg.system
    absorption = absorption_coefficient_per_m(s.frequency_hz, Atmosphere(**asdict(s.atmosphere)))
    return Propagation(s.frequency_hz, absorption, cfg.channel)


@dataclass(frozen=True)
class LinkRandomness:
    """What one link draws from the generator, in this order: the scatter X [R, L, N_r, N_t] ~ CN(0, 1) (Rayleigh's
    whole channel, or the Rician scatter; None for pure LOS and multiray) and, for multiray, each NLOS ray's
    scattering point [R, L, 3]. A moving user keeps the points and evolves X (`channels.sequence`)."""

    scatter: np.ndarray | None
    points_m: tuple[np.ndarray, ...] = ()


@dataclass(frozen=True)
class UserLink:
    """A link that ends at the users (BS -> users, or RIS i -> users): its transmitter, the users it serves
    (a mask [K], or None: all), its random numbers and the extra loss on it; what a moving user re-evaluates."""

    tx: Node
    served: np.ndarray | None
    randomness: LinkRandomness
    extra_loss_db: float


@dataclass(frozen=True)
class SystemDraw:
    """One draw of the configured system: its channels, and the users' links as drawn (`UserLink`: the direct
    link first, then RIS 1..I's, None where a RIS serves no user), so that `channels.sequence` can move the users
    and keep everything else."""

    channel_set: ChannelSet
    users: Node
    user_links: list[UserLink | None]
    propagation: Propagation
    clutter_db_per_m: float
    retrace: Callable[[Node], tuple[np.ndarray, list[np.ndarray | None], dict[str, np.ndarray]]] | None = None
    """A traced draw's users' links at other positions of the users (W, every G_i, their gains, as
    `user_channels` gives them), traced again in its scene; None: re-evaluated from `user_links`."""


@dataclass(frozen=True)
class SystemNodes:
    """Where a draw's nodes stand (`channels.geometry`, ristool's frame) with their element layouts and gains: the
    BS, the chain's RISs and the users of every realization, and which RIS serves each user (`hops`, I_k)."""

    bs: Node
    ris: list[Node]
    users: Node
    hops: list[int]


def system_nodes(cfg: RootConfig, realizations: int, rng: Rng) -> SystemNodes:
    """The nodes of `realizations` draws of the configured system, the users' positions drawn from `rng` first
    (what every channel model, the traced one too, draws first, so that they stand on the same placements)."""
    s, sc = cfg.system, cfg.scenario
    lam = wavelength_m(s.frequency_hz)
    g_bs = db_to_linear(s.bs_antenna_gain_dbi)
    g_user = db_to_linear(s.user_antenna_gain_dbi)
    g_cell = (
        ris_element_gain(s.ris_spacing_wavelengths)
        if s.ris_element_gain_dbi is None
        else db_to_linear(s.ris_element_gain_dbi)
    )
    R = realizations
    users_m = user_positions_m(R, s.users, sc.distance_m, sc.user_half_width_m, rng)
    last_x_m = last_ris_x_m(sc.last_ris.value, sc.distance_m, sc.first_ris_x_m, sc.last_ris_x_m)
    ris_m = ris_positions_m(s.hop, last_x_m, sc.ris_offset_m, sc.first_ris_x_m, sc.first_ris_y_m)
    bs = Node(np.zeros((R, 1, 3)), ula_offsets_m(s.antennas, s.bs_spacing_wavelengths * lam), g_bs)
    users = Node(users_m, np.zeros((1, 3)), g_user)
    cell_offsets = upa_offsets_m(s.elements, s.ris_spacing_wavelengths * lam, s.ris_rows)
    ris = [Node(np.broadcast_to(p, (R, 1, 3)), cell_offsets, g_cell) for p in ris_m]
    return SystemNodes(bs, ris, users, user_hops(cfg))


def user_hops(cfg: RootConfig) -> list[int]:
    """I_k, the RIS of the chain that serves user k (0: the direct link alone): `scenario.user_hops`, or every
    user at the chain's end."""
    s, sc = cfg.system, cfg.scenario
    return [s.hop] * s.users if sc.user_hops is None else list(sc.user_hops)


def draw_rng(cfg: RootConfig, realizations: int, stream: tuple[int, ...], first: int) -> Rng:
    """The generator of a draw (`draw_channels`): realization r's own stream, or one stream for all (`stream`)."""
    if stream:
        return np.random.default_rng((cfg.seed, *stream))
    return PerRealization.of(cfg.seed, first, realizations, REALIZATION_STREAM)


def draw_extras(cfg: RootConfig, nodes: SystemNodes, gains: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A draw's extras: the setting's distance and seed, the users' and RISs' positions and the links' gains."""
    return {
        "distance_m": np.asarray(cfg.scenario.distance_m),
        "seed": np.asarray(cfg.seed),
        "user_positions_m": nodes.users.centres_m,
        "ris_positions_m": np.array([node.centres_m[0, 0] for node in nodes.ris]).reshape(-1, 3),
        **gains,
    }


def channel_set_of(
    cfg: RootConfig,
    W: np.ndarray,
    H: list[np.ndarray],
    G: list[np.ndarray | None],
    extras: dict[str, np.ndarray],
    first: int,
) -> ChannelSet:
    """The `ChannelSet` of drawn (or traced) links, in the config's precision, with its P_t and noise."""
    s = cfg.system
    noise_w = thermal_noise_w(s.bandwidth_hz, s.noise_figure_db, s.noise_temperature_k)
    dtype = np.complex64 if cfg.precision.value == "complex64" else np.complex128
    return ChannelSet(
        W=W.astype(dtype),
        H=[h.astype(dtype) for h in H],
        G=[None if g is None else g.astype(dtype) for g in G],
        pt_w=s.pt_w,
        noise_w=noise_w,
        bandwidth_hz=s.bandwidth_hz,
        extras=extras,
        first=first,
    )
