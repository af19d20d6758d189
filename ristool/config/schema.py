"""Dataclass schemas: the keys, their types and their default values, each declared here once. A composed config
is merged into these, so that a misspelt key or a value of the wrong type is refused with its name before any work
starts.

The defaults are the paper's Fig. 2 setting; `conf/` holds only presets (`system=fig3`, `profile=paper`, ...) and
the links from the top-level keys to the groups (`system.antennas: ${antennas}`). A field whose value always comes
through such a link has no default here (`MISSING`), so that the value itself is written in one place.
`compose.store_schemas` puts these defaults into Hydra's ConfigStore as the bases that `conf/` builds on.

Groups whose options carry different keys (`channel`, `method`) have one schema per option, chosen by the
option's `name`; see `GROUP_OPTION_SCHEMAS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from omegaconf import MISSING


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


class Scheduling(str, Enum):
    round_robin = "round_robin"
    none = "none"


class Precoder(str, Enum):
    zf = "zf"
    rzf = "rzf"


@dataclass
class AtmosphereConfig:
    """ITU-R P.676 atmosphere: temperature (K), total pressure (hPa), water-vapour density (g/m^3)."""

    temperature_k: float = 288.15
    pressure_hpa: float = 1013.25
    water_vapour_g_m3: float = 7.5


@dataclass
class SystemConfig:
    """Radio system: array sizes, carrier, band, power and the gains the paper leaves open (docs/model.md)."""

    name: str = MISSING  # the option's name, set by conf/system/<option>.yaml
    antennas: int = MISSING  # M, BS antennas (ULA): the top-level `antennas`
    users: int = MISSING  # K, single-antenna users: `users`
    elements: int = MISSING  # N_i, elements of every RIS (UPA): `elements`
    hop: int = MISSING  # I, RISs in the chain: `hop`
    pt_w: float = MISSING  # P_t, total transmit power (W): `pt`
    frequency_hz: float = 0.12e12
    bandwidth_hz: float = 12e9
    bs_spacing_wavelengths: float = 0.5
    ris_spacing_wavelengths: float = 2.0
    bs_antenna_gain_dbi: float = 0.0
    user_antenna_gain_dbi: float = 0.0
    ris_element_gain_dbi: float | None = None  # None: 10 log10(4 pi dx dy / lambda^2)
    noise_figure_db: float = 10.0
    noise_temperature_k: float = 290.0
    scheduling: Scheduling = Scheduling.round_robin  # K > M: serve the users in slots of at most M (evaluate)
    atmosphere: AtmosphereConfig = field(default_factory=AtmosphereConfig)


class LastRis(str, Enum):
    users = "users"
    halfway = "halfway"
    fixed = "fixed"


@dataclass
class ScenarioConfig:
    """Geometry of BS, RIS chain and users (docs/model.md, "Geometry")."""

    name: str = MISSING  # set by conf/scenario/<option>.yaml
    distance_m: float = MISSING  # BS to every user: the top-level `distance`
    user_half_width_m: float = 1.0  # users spread across the corridor, |y| <= min(this, distance / 2)
    ris_offset_m: float = 1.5  # RISs 2..I hang on the walls of a corridor along the BS-user axis, this far to each side
    first_ris_x_m: float = 0.5  # RIS 1 stands beside the BS, here
    first_ris_y_m: float = -0.5
    max_ris: int = 64  # RISs deployed (the paper's N = 64): a chain cannot be longer
    last_ris: LastRis = LastRis.users  # I >= 2: the last RIS beside the users (x = d), half-way, or at last_ris_x_m
    last_ris_x_m: float = 5.0  # last_ris=fixed: the last RIS's distance along the corridor from the BS
    user_clutter_db_per_m: float = 2.0  # loss per metre of every link that ends at a user
    direct_blockage_db: float = 0.0  # extra loss on the BS -> user links
    user_hops: list[int] | None = None  # I_k per user (0 = direct only); None: every user at the chain's end


@dataclass
class RayleighConfig:
    """Every link CN(0, beta) per element pair (the paper's simulations)."""

    name: str = "rayleigh"


@dataclass
class LosConfig:
    """Rician: a plane-wave LOS ray with array responses plus Rayleigh scatter; k_factor_db None = pure LOS."""

    name: str = "los"
    k_factor_db: float | None = 10.0


@dataclass
class MultirayConfig:
    """The paper's eq. 1 at the carrier: a LOS ray plus `rays` single-bounce NLOS rays with reflection loss."""

    name: str = "multiray"
    rays: int = 4
    reflection_loss_db: float = 10.0
    scatter_margin_m: float = 2.0  # scattering points uniform in the link's bounding box grown by this margin


@dataclass
class ZfConfig:
    """Zero forcing on the direct channel W only (no RIS): the paper's ideal benchmark."""

    name: str = "zf"
    power_allocation: PowerAllocation = PowerAllocation.waterfilling


@dataclass
class RandomConfig:
    """Random unit-modulus phases on every RIS of the chain, then ZF or regularised ZF on h_k."""

    name: str = "random"
    precoder: Precoder = Precoder.zf
    power_allocation: PowerAllocation = PowerAllocation.waterfilling


@dataclass
class ManifoldConfig:
    """WMMSE precoding alternating with Riemannian ascent on each RIS's phases (any number of hops)."""

    name: str = "manifold"
    max_iterations: int = 200  # outer iterations (one WMMSE step, then every RIS in turn)
    tolerance: float = 1e-5  # stop when an outer iteration raises the sum rate by less than this fraction
    restarts: int = 2  # starts per realization (spectral, random, more random); the best is kept
    phase_steps: int = 2  # Riemannian gradient steps per RIS per outer iteration
    wmmse_steps: int = 1  # WMMSE updates of F per outer iteration
    step_rad: float = 0.5  # initial largest per-element phase move of a gradient step (rad)


@dataclass
class AoConfig:
    """Wu & Zhang's alternating optimisation (single hop): SDR with Gaussian randomisation, then closed-form
    element-wise phase updates alternating with the precoder (MRT for K = 1, WMMSE for K > 1); docs/model.md."""

    name: str = "ao"
    randomizations: int = 100  # Gaussian randomisation draws per SDR solve
    max_iterations: int = 1000  # K > 1: alternations (element-wise phase sweeps, then WMMSE steps)
    tolerance: float = 1e-6  # stop when an alternation raises the sum rate by less than this fraction
    phase_sweeps: int = 1  # K > 1: element-wise passes over the N phases per alternation
    wmmse_steps: int = 1  # K > 1: WMMSE updates of F per alternation
    wmmse_start_steps: int = 30  # K > 1: WMMSE updates of F (from RZF) at the SDR start
    refinements: int = 50  # K = 1: closed-form phase / MRT alternations after the SDR
    sdr_eps: float = 1e-4  # K = 1: SCS's eps_abs and eps_rel for the SDR whose value is the reported bound
    gain_sdr_eps: float = 1e-3  # K > 1: the same for the total-gain SDR, which only proposes the start
    gain_sdr_max_iters: int = 200  # K > 1: cap on SCS iterations for that SDR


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

    name: str = "ddpg"
    gamma: float = 0.99  # beta, discount of future rewards
    actor_lr: float = 1e-3  # mu_a
    critic_lr: float = 1e-3  # mu_c
    tau: float = 1e-3  # tau_a = tau_c, soft target update
    decay: float = 0.005  # lambda_a = lambda_c, read by decay_mode
    decay_mode: DecayMode = DecayMode.weight_decay
    buffer_size: int = 100_000  # D
    batch_size: int = 16  # W
    target_every: int = 1  # U, steps between soft target updates
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    critic_activation: Activation = Activation.relu
    noise_std: float = 0.1  # Gaussian exploration noise on the (whitened) action
    noise_decay: float = 1.0  # multiplies noise_std after every episode
    init: InitMethod = InitMethod.maxmin  # the first previous action: the paper's max-min SINR or SVD
    penalty: float = 0.0  # weight of the beam-change penalty ||a_t - a_(t-1)||^2 / D_a (off by default)
    warmup: int = 16  # transitions before the first update (at least batch_size)
    checkpoint: str | None = None  # evaluate: start the agent from this trained checkpoint
    steps_per_episode: int = MISSING  # evaluate: T per realization (conf/method/ddpg.yaml: the profile's)
    reference: str | None = "manifold"  # train: this method's sum rate on each episode's channel, per row; None: off
    # Options beyond Table I (docs/model.md, "Beyond Table I"); the defaults are Table I as written.
    precoder: ActionPrecoder = ActionPrecoder.actor  # actor: F in the action; else the action holds only phases
    wmmse_steps: int = 3  # precoder=wmmse: WMMSE updates per action
    residual_scale: float = 0.0  # > 0: a = project(s_a + residual_scale tanh(actor output)); 0: a = actor output
    actor_zero_init: bool = False  # last actor layer 0 (+ bias = the episode's initial action if residual_scale = 0)
    anchor_scale: float = 1.0  # actor_zero_init: bias = this x the initial action; a step turns ~actor_lr / this rad
    anchor_decay: bool = True  # actor_zero_init: weight decay on the anchored bias too (false: only elsewhere)
    fresh_per_episode: bool = False  # new networks, optimisers and replay buffer for every channel (episode)
    reward_normalisation: RewardNormalisation = RewardNormalisation.none
    twin_critics: bool = False  # TD3: two critics, the smaller target value
    target_noise_std: float = 0.0  # TD3 target policy smoothing (whitened action units); 0: off
    target_noise_clip: float = 0.5  # ... clipped to +- this
    policy_delay: int = 1  # TD3: actor and target updates every this many critic updates
    updates_per_step: int = 1  # minibatch updates per environment step
    channel_state: bool = True  # the whitened channels in the state; false: the previous action alone
    online: bool = True  # evaluate: explore and learn while solving; false: the (checkpoint's) policy, frozen


class PhasePrecoder(str, Enum):
    """How a phase learner's F follows each action's phases theta (from the effective channel h(theta) alone)."""

    zf = "zf"  # ZF with water-filling on h(theta) (regularised ZF when K > M)
    wmmse = "wmmse"  # `wmmse_steps` WMMSE updates from that ZF, afresh for every action (ddpg_hybrid's F)
    tracking = "tracking"  # `wmmse_steps` WMMSE updates from the current phases' F, which is kept between steps


class PhaseStart(str, Enum):
    """Where a phase learner starts: every theta = 1, the spectral closed form, or the better of the two."""

    ones = "ones"
    spectral = "spectral"
    best = "best"


@dataclass
class EsConfig:
    """The reward-only population learner (antithetic evolution strategies on the RIS angles, Adam); F from each
    action's effective channel (docs/model.md, "Learning from rewards alone")."""

    name: str = "es"
    population: int = 32  # P perturbed actions per step (antithetic pairs; P + 1 reward evaluations a step)
    sigma_rad: float = 0.1  # standard deviation of each angle's perturbation
    lr_rad: float = 0.05  # Adam's step size on the angles
    evaluations: int = 20_000  # evaluate: reward evaluations per realization, the start's included
    precoder: PhasePrecoder = PhasePrecoder.tracking
    wmmse_steps: int = 1  # precoder = wmmse | tracking: WMMSE updates per action
    refresh: float = 1e-4  # tracking: share of RZF's power mixed into the kept F before an action's WMMSE steps
    start: PhaseStart = PhaseStart.best
    reference: str | None = "manifold"  # train: this method's sum rate on each episode's channel, per row; None: off


@dataclass
class ProfileConfig:
    """Budgets: channel realizations an evaluation averages over; DDPG's episodes Z and steps T."""

    name: str = MISSING  # set by conf/profile/<option>.yaml
    realizations: int = 32
    episodes: int = 4  # Z
    steps_per_episode: int = 500  # T
    checkpoint_every: int = 500  # training steps between checkpoints


@dataclass
class RisConfig:
    """Practical RIS phase control, applied to any method's solution."""

    phase_bits: int | None = None  # None: continuous phases; b: 2^b levels
    local_search: bool = False  # after quantising, an element-wise search over the 2^b levels
    local_search_sweeps: int = 2  # passes over every element of every RIS


@dataclass
class RootConfig:
    """The whole config. Top-level keys are the ones users override; the groups interpolate them."""

    hop: int = 2  # I, RISs in the chain (system.hop)
    pt: float = 10.0  # P_t (W) (system.pt_w)
    distance: float = 10.0  # BS to users (m) (scenario.distance_m)
    seed: int = 0  # seeds every random draw (channels, random phases, the agent)
    device: Device = Device.auto
    precision: Precision = Precision.complex64
    output_dir: str | None = None  # the run folder; None: results/<job>/<timestamp>
    antennas: int = 8  # M (system.antennas)
    users: int = 8  # K (system.users)
    elements: int = 128  # N_i (system.elements)
    channel_file: str | None = None  # a channel file (.npz or .mat) to read instead of generating (also `channels=`)
    resume: bool = False  # train: continue the run in output_dir from its last checkpoint
    logger: Logger = Logger.none  # train: tb also writes TensorBoard scalars to output_dir/tb
    csi_error: float = 0.0  # methods design on H + E, E ~ CN(0, csi_error x the link's mean power); rates use H
    ris: RisConfig = field(default_factory=RisConfig)
    system: SystemConfig = field(default_factory=SystemConfig)
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    channel: Any = None  # one of GROUP_OPTION_SCHEMAS["channel"]
    method: Any = None  # one of GROUP_OPTION_SCHEMAS["method"]
    profile: ProfileConfig = field(default_factory=ProfileConfig)


@dataclass(frozen=True)
class Method:
    """One `method=NAME`: its schema, its solver and what the help says of it.

    solver: the import path of `solve(cfg, channels, generator) -> Solution` in `ristool/methods/`, imported when
    the method runs (by `methods.base.get_method`, through Hydra's `get_method`, as for a `_target_`), so that the
    config layer names the solvers without importing anything above it.
    The methods whose schema is `DdpgConfig` run the agent (`DDPG_METHODS`), which `ristool train` trains.
    """

    schema: type
    solver: str
    help: str
    label: str  # in the figures' legends


METHODS: dict[str, Method] = {
    "zf": Method(ZfConfig, "ristool.methods.zero_forcing.solve_zf", "ZF on the direct channel, no RIS", "ZF, no RIS"),
    "random": Method(RandomConfig, "ristool.methods.random_phase.solve_random", "random phases, then ZF", "random RIS"),
    "ao": Method(
        AoConfig, "ristool.methods.alternating.solve_ao", "SDR + alternating optimisation, one hop", "AO (Wu & Zhang)"
    ),
    "manifold": Method(
        ManifoldConfig, "ristool.methods.manifold.solve_manifold", "WMMSE + manifold ascent, any hop", "manifold"
    ),
    "ddpg": Method(DdpgConfig, "ristool.methods.ddpg.solve_ddpg", "the DDPG agent of Table I", "DDPG (Table I)"),
    "ddpg_hybrid": Method(
        DdpgConfig, "ristool.methods.ddpg.solve_ddpg", "DDPG on the phases, F in closed form", "DDPG hybrid"
    ),
    "es": Method(
        EsConfig, "ristool.methods.population.solve_es", "evolution strategies on the phases, from rewards", "ES"
    ),
}
"""The one table of methods: the config's schemas, the ConfigStore bases, the CLI help, the figures' labels and
order and the solvers read it; `conf/method/NAME.yaml` is each one's preset (a test checks that the two agree)."""

DDPG_METHODS = tuple(name for name, method in METHODS.items() if method.schema is DdpgConfig)
"""The methods that run the agent (one code path, `DdpgConfig`), Table I's first."""
LEARNERS = tuple(name for name, method in METHODS.items() if method.schema in (DdpgConfig, EsConfig))
"""The methods that learn from rewards, which `ristool train` trains: both DDPG agents and the population learner."""
TRAIN_METHOD = "ddpg"
"""The method `ristool train` (and a sweep's job=train) runs unless told otherwise: Table I's agent."""
assert TRAIN_METHOD in DDPG_METHODS

GROUP_OPTION_SCHEMAS: dict[str, dict[str, type]] = {
    "channel": {"rayleigh": RayleighConfig, "los": LosConfig, "multiray": MultirayConfig},
    "method": {name: method.schema for name, method in METHODS.items()},
}


@dataclass
class BasicLauncherConfig:
    """Hydra's basic launcher: the jobs one after another in this process's child."""

    name: str = "basic"


@dataclass
class JoblibLauncherConfig:
    """hydra-joblib-launcher: local worker processes."""

    name: str = "joblib"
    n_jobs: int | None = None  # jobs at once; None: this machine's cores


@dataclass
class SubmititLocalLauncherConfig:
    """hydra-submitit-launcher's local executor: the SLURM code path, run as local processes."""

    name: str = "submitit_local"
    n_jobs: int | None = None  # tasks at once (the jobs are shared among them); None: this machine's cores
    timeout_min: int = 60  # per task


@dataclass
class SlurmLauncherConfig:
    """hydra-submitit-launcher on a SLURM cluster: one array task per `jobs_per_task` jobs."""

    name: str = "slurm"
    partition: str | None = None
    account: str | None = None
    qos: str | None = None
    timeout_min: int = 60  # per task
    gpus_per_node: int = 0
    cpus_per_task: int = 2
    mem_gb: int = 8
    array_parallelism: int = 256  # tasks running at once
    jobs_per_task: int = 1  # small jobs packed into one task, run one after another
    setup: list[str] = field(default_factory=list)  # shell lines run before each task (module load ..., source ...)


LAUNCHER_SCHEMAS: dict[str, type] = {
    "basic": BasicLauncherConfig,
    "joblib": JoblibLauncherConfig,
    "submitit_local": SubmititLocalLauncherConfig,
    "slurm": SlurmLauncherConfig,
}
