"""Draw channel realizations from the config: geometry -> large-scale gains -> small-scale fading.

Each link between a transmitting node (centre c_t, element offsets p_t, [N_t, 3]) and a receiving node
(c_r, p_r, [N_r, 3]) at distance d = |c_r - c_t| is an [N_r, N_t] matrix whose mean power per entry is the
link's large-scale gain beta (`ristool.physics.link_budget.link_gain`). The small-scale model is one of

    rayleigh : H = sqrt(beta) X, X_nm ~ CN(0, 1) i.i.d. (the paper's simulations)
    los      : H = sqrt(beta) (sqrt(K/(K+1)) L(u) + sqrt(1/(K+1)) X), Rician with K-factor K
    multiray : H = sqrt(beta) L(u) + sum_s sqrt(beta_s Gamma) L_s   (the paper's eq. 1 at the carrier)

with the plane-wave LOS matrix L(u)_nm = exp(-j 2 pi d / lambda) conj(a_r(u))_n a_t(u)_m, u the unit vector from
transmitter to receiver and a(u)_n = exp(j 2 pi / lambda p_n . u) (`geometry.array_response`). A NLOS ray s
bounces off a scattering point z_s, travels d_s = |z_s - c_t| + |c_r - z_s| and loses Gamma (reflection loss).

`channel.wavefront=spherical` (los and multiray) replaces the plane wave by each element pair's own distance
d_nm = |(c_r + p_r,n) - (c_t + p_t,m)| (`_spherical_los`): sqrt(beta) L(u) becomes the matrix
S_nm = sqrt(beta(d_nm)) exp(-j 2 pi d_nm / lambda), and a NLOS ray's phases follow each element's own path
|z_s - (c_t + p_t,m)| + |(c_r + p_r,n) - z_s| (`_spherical_response`). The two agree to first order in p / d, so
they meet beyond the Fraunhofer distance 2 D^2 / lambda. Both forms draw the same random numbers in the same
order (users, Rician scatter, scattering points), so a plane and a spherical draw of one seed share them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np
import torch

from ristool.channels.channel_set import Channels, ChannelSet
from ristool.channels.files import load_channels
from ristool.channels.geometry import (
    array_response,
)
from ristool.channels.nodes import (
    LinkRandomness,
    Node,
    Propagation,
    SystemDraw,
    UserLink,
    channel_set_of,
    draw_extras,
    draw_rng,
    propagation_of,
    system_nodes,
)
from ristool.channels.streams import Rng
from ristool.config.schema import LosConfig, MultirayConfig, RaytracedConfig, RootConfig, Wavefront
from ristool.physics.link_budget import (
    db_to_linear,
    link_gain,
)
from ristool.system_model import DTYPES


def _cn(rng: Rng, shape: tuple[int, ...]) -> np.ndarray:
    """CN(0, 1) samples."""
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / math.sqrt(2.0)


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / norm, norm[..., 0]


def _plane_wave(tx: Node, rx: Node, direction: np.ndarray, length_m: np.ndarray, wavelength: float) -> np.ndarray:
    """L [R, L, N_r, N_t] for rays leaving tx along `direction` and reaching rx along it ([R, L, 3])."""
    a_t = array_response(tx.offsets_m, direction, wavelength)  # [R, L, N_t]
    a_r = array_response(rx.offsets_m, direction, wavelength)  # [R, L, N_r]
    phase = np.exp(-2j * math.pi * length_m / wavelength)[..., None, None]
    return phase * np.conj(a_r)[..., :, None] * a_t[..., None, :]


PAIRS_PER_CHUNK = 1 << 20
"""Element pairs whose distances `_spherical_los` holds at once (8 MiB per float64 array): the RIS-RIS link of
N = 4096 (N^2 = 16.8 M pairs per realization) is computed in 16 such row blocks."""


def _pair_distances_m(centre_m: np.ndarray, rx_offsets_m: np.ndarray, tx_offsets_m: np.ndarray) -> np.ndarray:
    """d [B, n, m] = |centre_b + p_r,n - p_t,m| (float64): the element-pair distances of B links whose receiving
    centre lies `centre_m` [B, 3] from the transmitting one, rx_offsets_m [n, 3], tx_offsets_m [m, 3]."""
    squared = np.zeros((centre_m.shape[0], rx_offsets_m.shape[0], tx_offsets_m.shape[0]))
    for c in range(3):
        squared += (centre_m[:, None, None, c] + rx_offsets_m[None, :, None, c] - tx_offsets_m[None, None, :, c]) ** 2
    return np.sqrt(squared)


def _spherical_los(tx: Node, rx: Node, gain: Callable[[np.ndarray], np.ndarray], wavelength: float) -> np.ndarray:
    """S [R, L, N_r, N_t], S_nm = sqrt(beta(d_nm)) exp(-j 2 pi d_nm / lambda) with each element pair's own
    distance d_nm = |(c_r + p_r,n) - (c_t + p_t,m)| and `gain` = beta (isotropic elements, F = 1, as the plane
    wave has). Computed in float64, in blocks of at most PAIRS_PER_CHUNK pairs (whole links while they are
    small, else row blocks of one link), so no [R, N_r, N_t, 3] array is built."""
    centre_m = (rx.centres_m - tx.centres_m).reshape(-1, 3)  # [B, 3], B = R L
    n_r, n_t = rx.offsets_m.shape[0], tx.offsets_m.shape[0]
    out = np.empty((centre_m.shape[0], n_r, n_t), dtype=np.complex128)
    links = max(1, PAIRS_PER_CHUNK // (n_r * n_t))
    rows = max(1, PAIRS_PER_CHUNK // n_t)
    for b in range(0, centre_m.shape[0], links):
        for n in range(0, n_r, rows):
            d = _pair_distances_m(centre_m[b : b + links], rx.offsets_m[n : n + rows], tx.offsets_m)
            out[b : b + links, n : n + rows] = np.sqrt(gain(d)) * np.exp(-2j * math.pi / wavelength * d)
    return out.reshape(*rx.centres_m.shape[:-1], n_r, n_t)


def _spherical_response(offsets_m: np.ndarray, from_point_m: np.ndarray, wavelength: float) -> np.ndarray:
    """exp(-j 2 pi |v + p_n| / lambda) [..., N] of every element p_n ([N, 3]) of an array whose centre lies
    v = `from_point_m` [..., 3] from a point: the spherical wave between that point and each element."""
    distance = np.linalg.norm(from_point_m[..., None, :] + offsets_m, axis=-1)
    return np.exp(-2j * math.pi / wavelength * distance)


def draw_link_randomness(tx: Node, rx: Node, model: object, rng: Rng) -> LinkRandomness:
    """The random numbers of the link from `tx` to `rx` under `model`, drawn from `rng`."""
    shape = (
        *np.broadcast_shapes(tx.centres_m.shape, rx.centres_m.shape)[:-1],
        rx.offsets_m.shape[0],
        tx.offsets_m.shape[0],
    )
    if isinstance(model, LosConfig):
        return LinkRandomness(None if model.k_factor_db is None else _cn(rng, shape))
    if isinstance(model, MultirayConfig):
        low = np.minimum(tx.centres_m, rx.centres_m) - model.scatter_margin_m
        high = np.maximum(tx.centres_m, rx.centres_m) + model.scatter_margin_m
        return LinkRandomness(None, tuple(rng.uniform(low, high) for _ in range(model.rays)))
    return LinkRandomness(_cn(rng, shape))


def link_channel(
    tx: Node,
    rx: Node,
    propagation: Propagation,
    randomness: LinkRandomness,
    clutter_db_per_m: float = 0.0,
    extra_loss_db: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Channel matrices [R, L, N_r, N_t] from `tx` (one node per realization) to each of the L nodes of `rx`,
    and their large-scale gains beta [R, L] (at the centres' distance, whatever the wavefront), from the link's
    random numbers (`draw_link_randomness`) and the nodes' positions.

    With `wavefront=spherical` the LOS part is `_spherical_los`. A NLOS ray's phases are each element's own path
    |z - (c_t + p_t,m)| + |(c_r + p_r,n) - z| (a rank-one outer product of two spherical responses); its
    amplitude sqrt(beta(d_s) Gamma) is the ray's centre length d_s's, as with the plane wave. The Rician scatter
    X keeps the centres' beta."""
    direction, distance = _unit(rx.centres_m - tx.centres_m)  # [R, L, 3], [R, L]

    def gain(d: np.ndarray) -> np.ndarray:
        return link_gain(
            d,
            propagation.frequency_hz,
            propagation.absorption_per_m,
            tx.gain,
            rx.gain,
            clutter_db_per_m,
            extra_loss_db,
        )

    beta = gain(distance)
    model = propagation.model
    amplitude = np.sqrt(beta)[..., None, None]
    scatter = randomness.scatter
    spherical = isinstance(model, LosConfig | MultirayConfig) and model.wavefront == Wavefront.spherical
    if isinstance(model, LosConfig) and spherical:
        los = _spherical_los(tx, rx, gain, propagation.wavelength_m)
        if scatter is None or model.k_factor_db is None:
            return los, beta
        k = db_to_linear(model.k_factor_db)
        return math.sqrt(k / (k + 1)) * los + math.sqrt(1 / (k + 1)) * amplitude * scatter, beta
    if isinstance(model, LosConfig):
        los = _plane_wave(tx, rx, direction, distance, propagation.wavelength_m)
        if scatter is None or model.k_factor_db is None:
            return amplitude * los, beta
        k = db_to_linear(model.k_factor_db)
        return amplitude * (math.sqrt(k / (k + 1)) * los + math.sqrt(1 / (k + 1)) * scatter), beta
    if isinstance(model, MultirayConfig):
        if spherical:
            h = _spherical_los(tx, rx, gain, propagation.wavelength_m)
        else:
            h = amplitude * _plane_wave(tx, rx, direction, distance, propagation.wavelength_m)
        reflection = db_to_linear(-model.reflection_loss_db)
        for point in randomness.points_m:
            out_dir, out_len = _unit(point - tx.centres_m)
            in_dir, in_len = _unit(rx.centres_m - point)
            length = out_len + in_len
            if spherical:
                a_t = _spherical_response(tx.offsets_m, tx.centres_m - point, propagation.wavelength_m)
                a_r = _spherical_response(rx.offsets_m, rx.centres_m - point, propagation.wavelength_m)
                ray = np.sqrt(gain(length) * reflection)[..., None, None]
                h = h + ray * a_r[..., :, None] * a_t[..., None, :]
                continue
            a_t = array_response(tx.offsets_m, out_dir, propagation.wavelength_m)
            a_r = array_response(rx.offsets_m, in_dir, propagation.wavelength_m)
            phase = np.exp(-2j * math.pi * length / propagation.wavelength_m)
            ray_amp = np.sqrt(gain(length) * reflection) * phase
            h = h + ray_amp[..., None, None] * np.conj(a_r)[..., :, None] * a_t[..., None, :]
        return h, beta
    assert scatter is not None
    return amplitude * scatter, beta


def user_channels(
    user_links: list[UserLink | None],
    users: Node,
    propagation: Propagation,
    clutter_db_per_m: float,
    randomness: list[LinkRandomness | None] | None = None,
) -> tuple[np.ndarray, list[np.ndarray | None], dict[str, np.ndarray]]:
    """W [R, K, M] and every G_i [R, K, N_i] (None where RIS i serves no user), complex128, over `user_links`
    (`SystemDraw.user_links`) with the users at `users` and each link's random numbers `randomness` (default: as
    drawn); and their gains (`gain_W`, `gain_Gi`, [R, K])."""
    links: list[np.ndarray | None] = []
    gains: dict[str, np.ndarray] = {}
    for i, link in enumerate(user_links):
        name = "W" if i == 0 else f"G{i}"
        if link is None:
            links.append(None)
            continue
        moved = None if randomness is None else randomness[i]
        chosen = link.randomness if moved is None else moved
        h, beta = link_channel(link.tx, users, propagation, chosen, clutter_db_per_m, link.extra_loss_db)
        if link.served is None:
            links.append(h[:, :, 0, :])
            gains[f"gain_{name}"] = beta
            continue
        links.append(h[:, :, 0, :] * link.served[None, :, None])
        gains[f"gain_{name}"] = beta * link.served[None, :]
    W = links[0]
    assert W is not None
    return W, links[1:], gains


def draw_channels(
    cfg: RootConfig, realizations: int | None = None, stream: tuple[int, ...] = (), first: int | None = None
) -> ChannelSet:
    """R = `realizations` (default `cfg.profile.realizations`) channel draws of the configured system.

    Reproducible: without `stream`, realization r (r = first .. first + R - 1; `first` by default
    `cfg.profile.first_realization`) comes from its own stream (seed, r, REALIZATION_STREAM) (`channels.streams`),
    so that it is the same draw whatever R, chunking or launcher; with `stream` (an episode number, for one draw
    per training episode; a training pool's words), all R come from one numpy Generator seeded by (seed, *stream).
    """
    return draw_system(cfg, realizations, stream, first).channel_set


def draw_system(
    cfg: RootConfig, realizations: int | None = None, stream: tuple[int, ...] = (), first: int | None = None
) -> SystemDraw:
    """`draw_channels`'s draw, with the users' links as drawn (`SystemDraw`); a traced channel model's from its
    scene (`channels.raytraced`)."""
    sc = cfg.scenario
    R = cfg.profile.realizations if realizations is None else realizations
    first = cfg.profile.first_realization if first is None else first
    if isinstance(cfg.channel, RaytracedConfig):
        from ristool.channels.raytraced import traced_system

        return traced_system(cfg, R, stream, first)
    rng = draw_rng(cfg, R, stream, first)
    propagation = propagation_of(cfg)
    nodes = system_nodes(cfg, R, rng)
    bs, ris, users = nodes.bs, nodes.ris, nodes.users
    model = cfg.channel

    user_links: list[UserLink | None] = [
        UserLink(bs, None, draw_link_randomness(bs, users, model, rng), sc.direct_blockage_db)
    ]
    H: list[np.ndarray] = []
    ris_gains: dict[str, np.ndarray] = {}
    previous = bs
    for i, node in enumerate(ris, start=1):
        h, beta_h = link_channel(previous, node, propagation, draw_link_randomness(previous, node, model, rng))
        H.append(h[:, 0])
        ris_gains[f"gain_H{i}"] = beta_h[:, 0]
        previous = node
    for i, node in enumerate(ris, start=1):
        served = np.array([h == i for h in nodes.hops])
        randomness = draw_link_randomness(node, users, model, rng) if served.any() else None
        user_links.append(None if randomness is None else UserLink(node, served, randomness, 0.0))
    W, G, gains = user_channels(user_links, users, propagation, sc.user_clutter_db_per_m)
    extras = draw_extras(cfg, nodes, {"gain_W": gains.pop("gain_W"), **ris_gains, **gains})
    channel_set = channel_set_of(cfg, W, H, G, extras, first if not stream else 0)
    return SystemDraw(channel_set, users, user_links, propagation, sc.user_clutter_db_per_m)


def realization_bytes(cfg: RootConfig) -> int:
    """The bytes of one realization's channel entries as drawn, in complex128: K M + N_1 M + sum_i N_i N_(i-1)
    + K sum_i N_i."""
    s = cfg.system
    K, M, N = s.users, s.antennas, s.elements
    entries = K * M + (N * M + (s.hop - 1) * N * N + s.hop * K * N if s.hop else 0)
    return 16 * entries


def channel_chunks(cfg: RootConfig) -> Iterator[ChannelSet]:
    """The realizations a job runs on (`profile.first_realization` onwards), as `prepare_channels` gives them, in
    chunks of at most `profile.chunk_mb` of complex128 entries: one chunk where they fit or come from a file;
    else consecutive realizations, each from its own stream as always (`draw_channels`), so the chunk size
    changes no draw."""
    R, first = cfg.profile.realizations, cfg.profile.first_realization
    size = max(1, int(cfg.profile.chunk_mb * 2**20 // realization_bytes(cfg)))  # realizations a chunk holds
    if cfg.channel_file or size >= R:
        yield prepare_channels(cfg)
        return
    for start in range(0, R, size):
        yield draw_channels(cfg, min(R, start + size) - start, first=first + start)


def episode_channels(cfg: RootConfig, episode: int, device: torch.device) -> Channels:
    """The channel of training episode `episode` (one realization, its own stream of `cfg.seed`), on `device` in
    `cfg.precision`: what `ristool train` plays as that episode, and the benchmarks and diagnosis with it."""
    return Channels.from_set(draw_channels(cfg, 1, stream=(episode,)), device, DTYPES[cfg.precision.value])


def prepare_channels(cfg: RootConfig) -> ChannelSet:
    """The realizations a job runs on: the channel file named by `channel_file=PATH`, or fresh draws of the
    configured system (realizations `profile.first_realization` onwards)."""
    if cfg.channel_file:
        return load_channels(cfg.channel_file)
    return draw_channels(cfg)
