"""Dataclass schemas: the keys, their types, their default values, their ranges and what they mean, each declared
here once, in the key's one line: `key(default, meaning, range)` (`keys.py`). A composed config is merged into
these, so that a misspelt key or a value of the wrong type is refused with its name before any work starts, and
`ranges.check_ranges` refuses a value outside its range; docs/keys.md's table is written from these lines.

The defaults are the paper's Fig. 2 setting; `conf/` holds only presets (`system=fig3`, `profile=paper`, ...) and
the links from the top-level keys to the groups (`system.antennas: ${antennas}`). A field whose value always comes
through such a link has no default here (`MISSING`), so that the value itself is written in one place.
`compose.store_schemas` puts these defaults into Hydra's ConfigStore as the bases that `conf/` builds on.

Groups whose options carry different keys (`channel`, `method`) have one schema per option, chosen by the
option's `name`; see `GROUP_OPTION_SCHEMAS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any

from omegaconf import MISSING

from ristool.config.keys import (
    ANY,
    COUNT,
    DB_GAIN,
    DB_LOSS,
    LEARNING_RATE,
    MINUTES,
    RADIANS,
    SCS_EPS,
    SEED_MAX,
    STD,
    TOLERANCE,
    WMMSE_UPDATES,
    Interval,
    Method,
    at_least,
    key,
    positive,
)
from ristool.config.plugins import plugin_methods


class Device(str, Enum):
    auto = "auto"
    cpu = "cpu"
    cuda = "cuda"


class Precision(str, Enum):
    complex64 = "complex64"
    complex128 = "complex128"


class PowerAllocation(str, Enum):
    waterfilling = "waterfilling"
    equal = "equal"


class PhaseStep(str, Enum):
    tangent = "tangent"
    aligned = "aligned"


class ClimbStart(str, Enum):
    policy = "policy"
    spectral = "spectral"
    random = "random"


class Scheduling(str, Enum):
    round_robin = "round_robin"
    none = "none"


class Precoder(str, Enum):
    zf = "zf"
    rzf = "rzf"


@dataclass
class AtmosphereConfig:
    """ITU-R P.676 atmosphere of the molecular absorption k(f)."""

    temperature_k: float = key(288.15, "temperature (K)", positive("K"))
    pressure_hpa: float = key(1013.25, "total pressure (hPa)", positive("hPa"))
    water_vapour_g_m3: float = key(7.5, "water-vapour density (g/m^3)", at_least(0, "g/m^3"))


@dataclass
class SystemConfig:
    """Radio system: array sizes, carrier, band, power and the gains the paper leaves open (docs/model.md)."""

    name: str = key(MISSING, "the option's name, set by conf/system/<option>.yaml")
    antennas: int = key(MISSING, "M, BS antennas (ULA): the top-level `antennas`", COUNT)
    users: int = key(MISSING, "K, single-antenna users: `users`", COUNT)
    elements: int = key(MISSING, "N_i, elements of every RIS (UPA): `elements`", COUNT)
    hop: int = key(MISSING, "I, RISs in the chain: `hop`", at_least(0, "RISs in the chain"))
    pt_w: float = key(MISSING, "P_t, total transmit power (W): `pt`", positive("W"))
    frequency_hz: float = key(0.12e12, "f, carrier frequency (Hz)", positive("Hz"))
    bandwidth_hz: float = key(12e9, "B, bandwidth of the noise k T B F (Hz)", positive("Hz"))
    bs_spacing_wavelengths: float = key(0.5, "BS antenna spacing (wavelengths)", positive("wavelengths"))
    ris_spacing_wavelengths: float = key(2.0, "RIS element spacing dx = dy (wavelengths)", positive("wavelengths"))
    ris_rows: int | None = key(
        None, "rows of every RIS's UPA (vertical, z), a divisor of N_i; None: the most nearly square", COUNT
    )
    bs_antenna_gain_dbi: float = key(0.0, "G_t, gain of every BS antenna (dBi)", DB_GAIN)
    user_antenna_gain_dbi: float = key(0.0, "G_r, gain of every user's antenna (dBi)", DB_GAIN)
    ris_element_gain_dbi: float | None = key(
        None, "G_e of every RIS cell; None: 10 log10(4 pi dx dy / lambda^2)", DB_GAIN
    )
    noise_figure_db: float = key(
        10.0, "F, receiver noise figure (dB)", Interval(0, 100, what="dB; a noise figure is never negative")
    )
    noise_temperature_k: float = key(290.0, "T_0, noise temperature of k T_0 B F (K)", positive("K"))
    scheduling: Scheduling = key(Scheduling.round_robin, "K > M: serve the users in slots of at most M (evaluate)")
    atmosphere: AtmosphereConfig = key(factory=AtmosphereConfig, meaning="the atmosphere of the absorption k(f)")


class LastRis(str, Enum):
    users = "users"
    halfway = "halfway"
    fixed = "fixed"


@dataclass
class ScenarioConfig:
    """Geometry of BS, RIS chain and users (docs/model.md, "Geometry")."""

    name: str = key(MISSING, "the option's name, set by conf/scenario/<option>.yaml")
    distance_m: float = key(MISSING, "BS to every user (m): the top-level `distance`", positive("m"))
    user_half_width_m: float = key(
        1.0, "users spread across the corridor, |y| <= min(this, distance / 2) (m)", at_least(0, "m")
    )
    ris_offset_m: float = key(
        1.5,
        "RISs 2..I hang on the walls of a corridor along the BS-user axis, this far to each side (m)",
        positive("m"),
    )
    first_ris_x_m: float = key(0.5, "x of RIS 1, which stands beside the BS (m)", ANY)
    first_ris_y_m: float = key(-0.5, "y of RIS 1 (m)", ANY)
    max_ris: int = key(64, "RISs deployed (the paper's N = 64): a chain cannot be longer", COUNT)
    last_ris: LastRis = key(
        LastRis.users, "I >= 2: the last RIS beside the users (x = d), half-way, or at last_ris_x_m"
    )
    last_ris_x_m: float = key(
        5.0, "last_ris=fixed: the last RIS's distance along the corridor from the BS (m)", positive("m")
    )
    user_clutter_db_per_m: float = key(
        2.0, "loss per metre of every link that ends at a user (dB/m)", Interval(0, 100, what="dB/m")
    )
    direct_blockage_db: float = key(0.0, "extra loss on the BS -> user links (dB)", DB_LOSS)
    user_hops: list[int] | None = key(None, "I_k per user (0 = direct only); None: every user at the chain's end")


@dataclass
class RayleighConfig:
    """Every link CN(0, beta) per element pair (the paper's simulations)."""

    name: str = key("rayleigh", "the option's name")


class Wavefront(str, Enum):
    """How a ray crosses the arrays: one plane wave (far field, the paper's reading), or each element pair's own
    distance (spherical wave, near field); docs/model.md, "Spherical wavefronts"."""

    plane = "plane"
    spherical = "spherical"


@dataclass
class LosConfig:
    """Rician: a LOS ray (plane wave with array responses, or spherical wave) plus Rayleigh scatter."""

    name: str = key("los", "the option's name")
    k_factor_db: float | None = key(10.0, "Rician K factor, LOS to scatter power (dB); None: pure LOS", DB_GAIN)
    wavefront: Wavefront = key(
        Wavefront.plane, "plane: array responses (far field); spherical: each element pair's own distance"
    )


class TracedArrays(str, Enum):
    """How a traced path crosses the arrays (docs/model.md, "Ray-traced scenes"): `image`, one trace between the
    nodes' centres and each element pair's own path through the images of its bounces (near field, exact for
    specular reflections off plane faces); `plane`, one trace and a plane wave per path from its angles (far
    field); `elements`, every element its own device and every element pair traced (the reference, slow)."""

    image = "image"
    plane = "plane"
    elements = "elements"


@dataclass
class RaytracedConfig:
    """Every link of the chain traced by Sionna RT in a scene; ristool's geometry (BS at the origin, the RISs, the
    users' region along +x at `distance`) placed in the scene's coordinates at `origin_m`, turned by `heading_deg`."""

    name: str = key("raytraced", "the option's name")
    scene: str = key(
        "simple_street_canyon", "a scene bundled with Sionna RT (by name) or a Mitsuba XML file (by path)", path=True
    )
    origin_m: list[float] = key(
        meaning="where the BS (ristool's origin) stands in the scene's coordinates: [x, y, z] (m)",
        factory=lambda: [-12.0, -7.0, 2.0],
    )
    heading_deg: float = key(
        0.0, "the direction of ristool's +x (towards the users) in the scene's x-y plane, from its +x (degrees)", ANY
    )
    max_depth: int = key(2, "interactions (reflections, diffractions) per path at most", Interval(0, 8, what="a count"))
    diffraction: bool = key(False, "trace diffracted paths (Sionna's UTD, wedges and edges) beside the reflections")
    refraction: bool = key(False, "trace paths through the scene's slabs (walls, glass)")
    arrays: TracedArrays = key(
        TracedArrays.image,
        "image: each element pair's path through its bounces' images; plane: a plane wave per"
        " path; elements: every element pair traced",
    )
    samples_per_source: int = key(100_000, "rays shot from each transmitter to find the paths", COUNT)
    materials: dict[str, list[float]] = key(
        meaning="per ITU material type or scene material name: [relative permittivity, conductivity (S/m)] at the"
        " carrier, in place of P.2040's law extrapolated",
        factory=dict,
    )
    scenario_losses: bool = key(
        True, "the scenario's user clutter and direct-link blockage on the traced links too (false: the trace alone)"
    )
    cache_dir: str | None = key(
        "results/traced",
        "traced draws kept here, keyed by scene, placements, seed and version; None: trace always",
        path=True,
    )


@dataclass
class MultirayConfig:
    """The paper's eq. 1 at the carrier: a LOS ray plus `rays` single-bounce NLOS rays with reflection loss."""

    name: str = key("multiray", "the option's name")
    rays: int = key(4, "single-bounce NLOS rays per link, beside the LOS ray", at_least(0, "NLOS rays"))
    reflection_loss_db: float = key(10.0, "Gamma, the loss of every reflection (dB)", DB_LOSS)
    scatter_margin_m: float = key(
        2.0, "scattering points uniform in the link's bounding box grown by this margin (m)", at_least(0, "m")
    )
    wavefront: Wavefront = key(
        Wavefront.plane, "plane: array responses (far field); spherical: each element's own path length per ray"
    )


@dataclass
class ZfConfig:
    """Zero forcing on the direct channel W only (no RIS): the paper's ideal benchmark."""

    name: str = key("zf", "the option's name")
    power_allocation: PowerAllocation = key(
        PowerAllocation.waterfilling, "the users' powers: water-filling, or P_t / K each"
    )


@dataclass
class RandomConfig:
    """Random unit-modulus phases on every RIS of the chain, then ZF or regularised ZF on h_k."""

    name: str = key("random", "the option's name")
    precoder: Precoder = key(Precoder.zf, "F on h_k: ZF, or regularised ZF (MMSE)")
    power_allocation: PowerAllocation = key(
        PowerAllocation.waterfilling, "the users' powers: water-filling, or P_t / K each"
    )


@dataclass
class ManifoldConfig:
    """WMMSE precoding alternating with Riemannian ascent on each RIS's phases (any number of hops)."""

    name: str = key("manifold", "the option's name")
    max_iterations: int = key(200, "outer iterations (one WMMSE step, then every RIS in turn)", COUNT)
    tolerance: float = key(
        1e-5, "stop when an outer iteration raises the sum rate by less than this fraction", TOLERANCE
    )
    restarts: int = key(8, "starts per realization (spectral, random, more random); the best is kept", COUNT)
    warm_restarts: int | None = key(
        None, "starts of a warm-started decision (the previous decision's, then random); None: `restarts`", COUNT
    )
    warm_iterations: int | None = key(
        None, "outer iterations of a warm-started decision (a tracker's update); None: `max_iterations`", COUNT
    )
    phase_steps: int = key(2, "Riemannian gradient steps per RIS per outer iteration", COUNT)
    wmmse_steps: int = key(4, "WMMSE updates of F per outer iteration", COUNT)
    step_rad: float = key(0.5, "initial largest per-element phase move of a gradient step (rad)", RADIANS)
    phase_step: PhaseStep = key(
        PhaseStep.tangent,
        "a phase step along the Riemannian gradient (Guo et al.), or turning each element a share of its way to"
        " alignment with its gradient (faster at large N)",
    )
    compiled: bool | None = key(
        None,
        "the ascent compiled (numba), each draw alone on every core; None: compiled on the CPU, torch on a GPU;"
        " false: the torch batched reference (true with a GPU is refused)",
    )


@dataclass
class AoConfig:
    """Wu & Zhang's alternating optimisation (single hop): SDR with Gaussian randomisation, then closed-form
    element-wise phase updates alternating with the precoder (MRT for K = 1, WMMSE for K > 1); docs/model.md."""

    name: str = key("ao", "the option's name")
    randomizations: int = key(100, "Gaussian randomisation draws per SDR solve", COUNT)
    max_iterations: int = key(1000, "K > 1: alternations (element-wise phase sweeps, then WMMSE steps)", COUNT)
    tolerance: float = key(1e-6, "stop when an alternation raises the sum rate by less than this fraction", TOLERANCE)
    phase_sweeps: int = key(1, "K > 1: element-wise passes over the N phases per alternation", COUNT)
    wmmse_steps: int = key(1, "K > 1: WMMSE updates of F per alternation", COUNT)
    wmmse_start_steps: int = key(
        30, "K > 1: WMMSE updates of F (from RZF) at the SDR start", at_least(0, "WMMSE updates")
    )
    refinements: int = key(50, "K = 1: closed-form phase / MRT alternations after the SDR", at_least(0, "alternations"))
    sdr_eps: float = key(
        1e-4, "K = 1: SCS's eps_abs and eps_rel for the SDR whose value is the reported bound", SCS_EPS
    )
    gain_sdr_eps: float = key(1e-3, "K > 1: the same for the total-gain SDR, which only proposes the start", SCS_EPS)
    gain_sdr_max_iters: int = key(200, "K > 1: cap on SCS iterations for that SDR", COUNT)


class Logger(str, Enum):
    none = "none"
    tb = "tb"


class Activation(str, Enum):
    relu = "relu"
    tanh = "tanh"


class DecayMode(str, Enum):
    weight_decay = "weight_decay"
    per_episode = "per_episode"
    none = "none"


class InitMethod(str, Enum):
    svd = "svd"
    maxmin = "maxmin"
    random = "random"


class ActionPrecoder(str, Enum):
    """Where F comes from: the actor's action (Table I), or a closed form given the actor's phases."""

    actor = "actor"
    zf = "zf"  # ZF with water-filling on h(theta) (regularised ZF when K > M)
    wmmse = "wmmse"  # `wmmse_steps` WMMSE updates from that ZF / regularised ZF precoder


class RewardNormalisation(str, Enum):
    none = "none"
    initial = "initial"  # the agent learns from r / r_0 - 1, r_0 the rate of the episode's initial action


@dataclass
class DdpgConfig:
    """The paper's DDPG agent (Algorithm 1, Table I); docs/model.md gives each reading of the paper."""

    name: str = key("ddpg", "the option's name (ddpg or ddpg_hybrid)")
    gamma: float = key(0.99, "beta, discount of future rewards", Interval(0, 1, open_high=True, what="discount"))
    actor_lr: float = key(1e-3, "mu_a, the actor's learning rate", LEARNING_RATE)
    critic_lr: float = key(1e-3, "mu_c, the critic's learning rate", LEARNING_RATE)
    tau: float = key(1e-3, "tau_a = tau_c, soft target update", Interval(0, 1, open_low=True, what="soft-update rate"))
    decay: float = key(
        0.005, "lambda_a = lambda_c, read by decay_mode", Interval(0, 1, open_high=True, what="decay rate")
    )
    decay_mode: DecayMode = key(
        DecayMode.weight_decay, "decay as Adam's weight decay, as learning-rate decay per episode, or off"
    )
    buffer_size: int = key(100_000, "D, replay buffer capacity (transitions)", COUNT)
    batch_size: int = key(16, "W, minibatch size", COUNT)
    target_every: int = key(1, "U, steps between soft target updates", COUNT)
    hidden: list[int] = key(factory=lambda: [256, 256], meaning="widths of the two hidden layers of actor and critic")
    critic_activation: Activation = key(Activation.relu, "the critic's activation between its hidden layers")
    noise_std: float = key(0.1, "Gaussian exploration noise on the (whitened) action", STD)
    noise_decay: float = key(1.0, "multiplies noise_std after every episode", at_least(0, "factor per episode"))
    init: InitMethod = key(InitMethod.maxmin, "the first previous action: the paper's max-min SINR or SVD")
    penalty: float = key(
        0.0, "weight of the beam-change penalty ||a_t - a_(t-1)||^2 / D_a (off by default)", at_least(0, "weight")
    )
    warmup: int = key(16, "transitions before the first update (at least batch_size)", at_least(0, "transitions"))
    checkpoint: str | None = key(None, "evaluate: start the agent from this trained checkpoint", path=True)
    steps_per_episode: int = key(MISSING, "evaluate: T per realization (conf/method/ddpg.yaml: the profile's)", COUNT)
    reference: str | None = key(
        "manifold", "train: this method's sum rate on each episode's channel, per row; None: off"
    )
    # Options beyond Table I (docs/model.md, "Beyond Table I"); the defaults are Table I as written.
    precoder: ActionPrecoder = key(ActionPrecoder.actor, "actor: F in the action; else the action holds only phases")
    wmmse_steps: int = key(3, "precoder=wmmse: WMMSE updates per action", WMMSE_UPDATES)
    residual_scale: float = key(
        0.0,
        "> 0: a = project(s_a + residual_scale tanh(actor output)); 0: a = actor output",
        at_least(0, "move size (0: absolute actions)"),
    )
    actor_zero_init: bool = key(
        False, "last actor layer 0 (+ bias = the episode's initial action if residual_scale = 0)"
    )
    anchor_scale: float = key(
        1.0,
        "actor_zero_init: bias = this x the initial action; a step turns ~actor_lr / this rad",
        positive("bias scale"),
    )
    anchor_decay: bool = key(True, "actor_zero_init: weight decay on the anchored bias too (false: only elsewhere)")
    fresh_per_episode: bool = key(False, "new networks, optimisers and replay buffer for every channel (episode)")
    reward_normalisation: RewardNormalisation = key(
        RewardNormalisation.none, "initial: learn from r / r_0 - 1, r_0 the rate of the episode's initial action"
    )
    twin_critics: bool = key(False, "TD3: two critics, the smaller target value")
    target_noise_std: float = key(0.0, "TD3 target policy smoothing (whitened action units); 0: off", STD)
    target_noise_clip: float = key(0.5, "TD3: that smoothing noise clipped to +- this", at_least(0, "clip"))
    policy_delay: int = key(1, "TD3: actor and target updates every this many critic updates", COUNT)
    updates_per_step: int = key(1, "minibatch updates per environment step", COUNT)
    channel_state: bool = key(True, "the whitened channels in the state; false: the previous action alone")
    online: bool = key(True, "evaluate: explore and learn while solving; false: the (checkpoint's) policy, frozen")


class PhasePrecoder(str, Enum):
    """How a phase learner's F follows each action's phases theta (from the effective channel h(theta) alone)."""

    zf = "zf"  # ZF with water-filling on h(theta) (regularised ZF when K > M)
    wmmse = "wmmse"  # `wmmse_steps` WMMSE updates from that ZF, afresh for every action (ddpg_hybrid's F)
    tracking = "tracking"  # `wmmse_steps` WMMSE updates from the current phases' F, which is kept between steps


class PhaseStart(str, Enum):
    """Where a phase learner starts: every theta = 1, the spectral closed form, the better of the two, or the
    unfolded policy's decision."""

    ones = "ones"
    spectral = "spectral"
    best = "best"
    unfolded = "unfolded"


@dataclass
class EsConfig:
    """The reward-only population learner (antithetic evolution strategies on the RIS angles, Adam); F from each
    action's effective channel (docs/model.md, "Learning from rewards alone")."""

    name: str = key("es", "the option's name")
    population: int = key(
        32,
        "P perturbed actions per step (antithetic pairs; P + 1 reward evaluations a step)",
        Interval(2, 65536, what="perturbed actions per step, even"),
    )
    sigma_rad: float = key(0.1, "standard deviation of each angle's perturbation (rad)", RADIANS)
    lr_rad: float = key(0.05, "Adam's step size on the angles (rad)", RADIANS)
    evaluations: int = key(20_000, "evaluate: reward evaluations per realization, the start's included", COUNT)
    precoder: PhasePrecoder = key(
        PhasePrecoder.tracking, "F from each action's phases: ZF, WMMSE afresh, or WMMSE from the kept F"
    )
    wmmse_steps: int = key(1, "precoder = wmmse | tracking: WMMSE updates per action", WMMSE_UPDATES)
    refresh: float = key(
        1e-4,
        "tracking: share of RZF's power mixed into the kept F before an action's WMMSE steps",
        Interval(0, 1, open_high=True, what="share of the power"),
    )
    start: PhaseStart = key(
        PhaseStart.best,
        "the phases it starts from: all ones, the spectral closed form, the better, or method=unfolded's",
    )
    start_checkpoint: str | None = key(
        None,
        "start=unfolded: the policy's trained checkpoint (ristool train method=unfolded); None: untrained",
        path=True,
    )
    reference: str | None = key(
        "manifold", "train: this method's sum rate on each episode's channel, per row; None: off"
    )


@dataclass
class UnfoldedConfig:
    """The unfolded policy: a fixed count of WMMSE and phase-alignment layers whose per-layer parameters are
    learned over freshly drawn channels by the sum rate's gradient; one decision is one pass, no search
    (`beamforming.unfolded_layers`, `rl.unfolded_training`; docs/model.md, "The unfolded policy")."""

    name: str = key("unfolded", "the option's name")
    layers: int = key(4, "L, WMMSE + phase-alignment layers of a decision", COUNT)
    start_sweeps: int = key(
        2, "total-gain phase-alignment passes over the RISs before the first layer", at_least(0, "passes")
    )
    compiled: bool | None = key(
        None,
        "decide each channel by the compiled ascent (numba); None: compiled on the CPU, torch batches on a GPU;"
        " false: by the numpy reference, the same steps (true with a GPU is refused)",
    )
    checkpoint: str | None = key(
        None, "evaluate: the learned parameters of this training run; None: untrained", path=True
    )
    climb_iterations: int = key(
        10,
        "evaluate: after the policy, manifold's iterations from each of `climb_starts`, the best kept (the basin"
        " chosen as well as climbed); 0: the policy's decision alone",
        at_least(0, "iterations"),
    )
    climb_wmmse_steps: int = key(
        8, "evaluate: the climbs' WMMSE updates of F per iteration (on LOS channels F is what converges slowest)", COUNT
    )
    climb_starts: list[ClimbStart] = key(
        factory=lambda: [ClimbStart.policy, ClimbStart.spectral, ClimbStart.random],
        meaning="evaluate: where the climbs start: the policy's decision, the spectral phases, a random draw",
    )
    lr: float = key(0.02, "Adam's step size on the per-layer coefficients", LEARNING_RATE)
    batch_size: int = key(32, "train: channels per gradient step, drawn from the episode's pool", COUNT)
    draws_per_episode: int = key(512, "train: the pool of fresh channel draws of one episode", COUNT)
    validation_draws: int = key(32, "train: held-out draws the validation fraction is measured on", COUNT)
    validate_every: int = key(50, "train: steps between validations (also before the first and at the end)", COUNT)
    train_distances_m: list[float] | None = key(
        None, "train: the pool spreads over these BS-user distances (m); None: the config's `distance`"
    )
    train_pt_w: list[float] | None = key(None, "train: the pool spreads over these P_t (W); None: the config's `pt`")
    train_channels: list[str] | None = key(
        None,
        "train: the pool spreads over these channel models (options of conf/channel/, each as the config has it"
        " or with its defaults); None: the config's `channel`",
    )
    train_k_factors_db: list[float] | None = key(
        None, "train: the Rician K factors (dB) a los model of the pool spreads over; None: its own"
    )
    reference: str | None = key(
        "manifold", "train: the reference of the validation fraction; evaluate: of every draw; None: off"
    )


@dataclass
class ProfileConfig:
    """Budgets: channel realizations an evaluation averages over; DDPG's episodes Z and steps T."""

    name: str = key(MISSING, "the option's name, set by conf/profile/<option>.yaml")
    realizations: int = key(32, "channel realizations an evaluation averages over", COUNT)
    first_realization: int = key(
        0,
        "evaluate, generate: the first realization's number: realizations first .. first + realizations - 1 are drawn, each"
        " from its own stream (a sweep grown to more realizations runs only the new ones)",
        Interval(0, SEED_MAX, what="a realization number"),
    )
    episodes: int = key(4, "Z, training episodes (one channel each)", COUNT)
    steps_per_episode: int = key(500, "T, steps per episode", COUNT)
    checkpoint_every: int = key(500, "training steps between checkpoints", COUNT)
    chunk_mb: float = key(
        512.0,
        "evaluate: realizations whose channels exceed this (MB, drawn in complex128) are drawn and decided in"
        " chunks, each realization from a stream of its own",
        Interval(0, 1e7, open_low=True, what="MB"),
    )


@dataclass
class RisConfig:
    """Practical RIS phase control, applied to any method's solution."""

    phase_bits: int | None = key(
        None,
        "b, phase resolution: 2^b levels; None: continuous phases",
        Interval(1, 16, what="bits; null = continuous"),
    )
    local_search: bool = key(False, "after quantising, an element-wise search over the 2^b levels")
    local_search_sweeps: int = key(2, "passes over every element of every RIS", COUNT)


@dataclass
class MotionConfig:
    """Users who move (`speed_m_s`): the channel's time grid and how a moving evaluation is scored
    (docs/model.md, "Users who move")."""

    interval_ms: float = key(
        0.1, "the sequence's time step, a frame: decisions start and land on it (ms)", positive("ms")
    )
    duration_ms: float = key(5.0, "the sequence's length (ms): no decision is scored beyond it", positive("ms"))
    decisions: int = key(
        4, "decisions scored per realization: the frames from the first landing to the last one's end", COUNT
    )
    samples: int = key(
        64, "frames scored per realization, evenly spaced over the scored span (all, where fewer)", COUNT
    )
    paths: int = key(32, "plane waves per fading entry in the sum of sinusoids (Clarke's model)", COUNT)
    hold_gain: bool = key(
        True,
        "each user link keeps its drawn large-scale gain (the setting's distance) while its phases and fading move;"
        " false: the gain too follows the user",
    )
    warm_start: bool = key(False, "each decision starts from the previous one (manifold, es, unfolded)")


@dataclass
class CiConfig:
    """The confidence intervals beside every mean ristool reports (`ristool.intervals`; docs/model.md,
    "Intervals"): realizations are the resampled unit, the resampling seeded by `seed`."""

    level: float = key(
        0.95,
        "the confidence level of every interval",
        Interval(0, 1, open_low=True, open_high=True, what="a probability"),
    )
    resamples: int = key(9_999, "bootstrap resamples of a paired ratio or a reach", at_least(99, "resamples"))


@dataclass
class RootConfig:
    """The whole config. Top-level keys are the ones users override; the groups interpolate them."""

    hop: int = key(2, "I, RISs in the chain (system.hop)", at_least(0, "RISs in the chain; 0 = none"))
    pt: float = key(10.0, "P_t (W) (system.pt_w)", positive("transmit power in W"))
    distance: float = key(10.0, "BS to users (m) (scenario.distance_m)", positive("BS to users in m"))
    seed: int = key(
        0,
        "seeds every random draw (channels, random phases, the agent)",
        Interval(0, SEED_MAX, what="numpy and torch seeds, stored in int64 columns"),
    )
    device: Device = key(Device.auto, "the torch device; auto: cuda where there is one, else cpu")
    precision: Precision = key(Precision.complex64, "the complex dtype of the channels and the beamformers")
    output_dir: str | None = key(None, "the run folder; None: results/<job>/<timestamp>", path=True)
    antennas: int = key(8, "M (system.antennas)", COUNT)
    users: int = key(8, "K (system.users)", COUNT)
    elements: int = key(128, "N_i (system.elements)", COUNT)
    channel_file: str | None = key(
        None, "a channel file (.npz or .mat) to read instead of generating (also `channels=`)", path=True
    )
    resume: bool = key(False, "train: continue the run in output_dir from its last checkpoint")
    overwrite: bool = key(
        False, "replace the run already in output_dir (its files); false: such an output_dir is refused before any work"
    )
    logger: Logger = key(Logger.none, "train: tb also writes TensorBoard scalars to output_dir/tb")
    csi_error: float = key(
        0.0,
        "methods design on H + E, E ~ CN(0, csi_error x the link's mean power); rates use H",
        at_least(0, "error variance relative to each link's mean power"),
    )
    speed_m_s: float | None = key(
        None,
        "users' speed (m/s): evaluate scores each decision after its latency on the moving channel; None: it stands still",
        Interval(0, 300, what="m/s, a few hundred at most: walking to vehicles and high-speed trains, about 100 m/s"),
    )
    latency_ms: float | None = key(
        None,
        "speed_m_s: each decision's latency (ms); None: the method's median decision time measured here",
        at_least(0, "ms"),
    )
    ris: RisConfig = key(factory=RisConfig, meaning="practical RIS phase control (quantised phases, local search)")
    motion: MotionConfig = key(factory=MotionConfig, meaning="the moving channel's time grid and scoring (speed_m_s)")
    ci: CiConfig = key(factory=CiConfig, meaning="the confidence intervals beside every mean (level, resamples)")
    system: SystemConfig = key(factory=SystemConfig, meaning="the radio system: `system=<option>` of conf/system/")
    scenario: ScenarioConfig = key(
        factory=ScenarioConfig, meaning="the geometry: `scenario=<option>` of conf/scenario/"
    )
    channel: Any = key(None, "the channel model: `channel=<option>` of conf/channel/, its schema by option")
    method: Any = key(None, "the beamformer: `method=<option>` of conf/method/, its schema by option")
    profile: ProfileConfig = key(factory=ProfileConfig, meaning="the budgets: `profile=<option>` of conf/profile/")


BUILTIN_METHODS: dict[str, Method] = {
    "zf": Method(ZfConfig, "ristool.methods.zf.solve_zf", "ZF on the direct channel, no RIS", "ZF, no RIS"),
    "random": Method(RandomConfig, "ristool.methods.random.solve_random", "random phases, then ZF", "random RIS"),
    "ao": Method(AoConfig, "ristool.methods.ao.solve_ao", "SDR + alternating optimisation, one hop", "AO (Wu & Zhang)"),
    "manifold": Method(
        ManifoldConfig,
        "ristool.methods.manifold.solve_manifold",
        "WMMSE + manifold ascent, any hop",
        "manifold",
        warm_start=True,
    ),
    "ddpg": Method(DdpgConfig, "ristool.methods.ddpg.solve_ddpg", "the DDPG agent of Table I", "DDPG (Table I)"),
    "ddpg_hybrid": Method(
        DdpgConfig, "ristool.methods.ddpg.solve_ddpg", "DDPG on the phases, F in closed form", "DDPG hybrid"
    ),
    "es": Method(
        EsConfig,
        "ristool.methods.es.solve_es",
        "evolution strategies on the phases, from rewards",
        "ES",
        warm_start=True,
    ),
    "unfolded": Method(
        UnfoldedConfig,
        "ristool.methods.unfolded.solve_unfolded",
        "a trained unfolded WMMSE + phase-alignment policy: one pass a decision",
        "unfolded policy",
        warm_start=True,
    ),
}
"""ristool's own methods; `conf/method/NAME.yaml` is each one's preset (a test checks that the two agree)."""

PLUGINS = plugin_methods(BUILTIN_METHODS)
"""The methods installed packages add (`config.plugins`: entry points of `ristool.methods`), and the reasons for
any left out."""

METHODS: dict[str, Method] = {**BUILTIN_METHODS, **PLUGINS.methods}
"""The one table of methods: the config's schemas, the ConfigStore bases, the CLI help, the figures' labels and
order and the solvers read it. The methods whose schema is `DdpgConfig` run the agent (`DDPG_METHODS`)."""

DDPG_METHODS = tuple(name for name, method in METHODS.items() if method.schema is DdpgConfig)
"""The methods that run the agent (one code path, `DdpgConfig`), Table I's first."""
LEARNERS = tuple(name for name, method in METHODS.items() if method.schema in (DdpgConfig, EsConfig, UnfoldedConfig))
"""The methods that learn, which `ristool train` trains: both DDPG agents and the population learner (from
rewards), and the unfolded policy (from the sum rate's gradient)."""
TRAIN_METHOD = "ddpg"
"""The method `ristool train` (and a sweep's job=train) runs unless told otherwise: Table I's agent."""
assert TRAIN_METHOD in DDPG_METHODS

GROUP_OPTION_SCHEMAS: dict[str, dict[str, type]] = {
    "channel": {"rayleigh": RayleighConfig, "los": LosConfig, "multiray": MultirayConfig, "raytraced": RaytracedConfig},
    "method": {name: method.schema for name, method in METHODS.items()},
}


@dataclass
class BasicLauncherConfig:
    """One after another, in a child of this process (Hydra's basic launcher)."""

    name: str = key("basic", "the option's name")


@dataclass
class JoblibLauncherConfig:
    """In local worker processes (hydra-joblib-launcher)."""

    name: str = key("joblib", "the option's name")
    n_jobs: int | None = key(None, "jobs at once; None: this machine's cores", COUNT)


@dataclass
class SubmititLocalLauncherConfig:
    """Through submitit as local processes: the SLURM code path, tried on this machine (hydra-submitit-launcher's local
    executor)."""

    name: str = key("submitit_local", "the option's name")
    n_jobs: int | None = key(None, "tasks at once (the jobs are shared among them); None: this machine's cores", COUNT)
    timeout_min: int = key(60, "time limit per task (minutes)", MINUTES)


@dataclass
class SlurmLauncherConfig:
    """As a SLURM array, from the login node: one array task per `jobs_per_task` jobs (hydra-submitit-launcher)."""

    name: str = key("slurm", "the option's name")
    partition: str | None = key(None, "SLURM partition; None: the cluster's default")
    account: str | None = key(None, "SLURM account; None: the user's default")
    qos: str | None = key(None, "SLURM quality of service; None: the default")
    timeout_min: int = key(60, "time limit per task (minutes)", MINUTES)
    gpus_per_node: int = key(0, "GPUs per task's node", at_least(0, "GPUs"))
    cpus_per_task: int = key(2, "CPU cores per task", COUNT)
    mem_gb: int = key(8, "memory per task's node (GB)", at_least(1, "GB"))
    array_parallelism: int = key(256, "tasks running at once", COUNT)
    jobs_per_task: int = key(1, "small jobs packed into one task, run one after another", COUNT)
    setup: list[str] = key(factory=list, meaning="shell lines run before each task (module load ..., source ...)")


LAUNCHER_SCHEMAS: dict[str, type] = {
    "basic": BasicLauncherConfig,
    "joblib": JoblibLauncherConfig,
    "submitit_local": SubmititLocalLauncherConfig,
    "slurm": SlurmLauncherConfig,
}
DEFAULT_LAUNCHER = "joblib"
"""The launcher of `ristool sweep` without `launcher=`."""
