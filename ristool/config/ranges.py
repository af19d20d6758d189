"""The range of every integer and float key of every schema, in one table.

`check_ranges(obj, prefix)` walks a config's dataclasses and refuses the first value outside its range with a
one-line `RistoolError` naming the key. Keys are found by (schema, field name), so a field is checked wherever its
schema appears (`system.hop` and the top-level `hop` each against their own entry). A float must also be finite:
`nan`, `inf` and `1e400` are refused by every float key. Optional keys take null as well as their range.

Every int and float field of every schema has an entry here (a test walks the schemas to keep it so);
`python -m ristool.config.ranges` prints the table that docs/keys.md holds. Checks that join several keys
(`method.buffer_size >= method.batch_size`, `hop <= scenario.max_ris`, `scenario.user_hops`) stay in
`compose.check_values`.
"""

from __future__ import annotations

import math
import types
import typing
from dataclasses import dataclass, fields, is_dataclass
from typing import Any

from ristool.config import schema as s
from ristool.errors import RistoolError

# Seeds reach numpy's SeedSequence (any integer >= 0), torch.Generator.manual_seed (up to 2^64 - 1, after the
# offsets below 2^20 that derived generators add) and the int64 `seed` columns of metrics, rewards and the
# aggregated tables, which set the bound: 2^63 - 1.
SEED_MAX = 2**63 - 1


@dataclass(frozen=True)
class Interval:
    """low <= x <= high (strict where `open_low` / `open_high`); None: unbounded on that side."""

    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    what: str = ""  # the quantity and its unit, for the message: "a transmit power in W"

    def contains(self, value: float) -> bool:
        if isinstance(value, float) and not math.isfinite(value):
            return False
        if self.low is not None and (value <= self.low if self.open_low else value < self.low):
            return False
        return not (self.high is not None and (value >= self.high if self.open_high else value > self.high))

    def describe(self, integer: bool) -> str:
        kind = "an integer" if integer else "a finite number"
        low = "" if self.low is None else f"{'(' if self.open_low else '['}{_number(self.low)}"
        high = "" if self.high is None else f"{_number(self.high)}{')' if self.open_high else ']'}"
        if low and high:
            span = f"in {low}, {high}"
        elif low:
            span = f"{'>' if self.open_low else '>='} {_number(self.low)}"  # type: ignore[arg-type]
        elif high:
            span = f"{'<' if self.open_high else '<='} {_number(self.high)}"  # type: ignore[arg-type]
        else:
            span = ""
        return " ".join(part for part in (kind, span, f"({self.what})" if self.what else "") if part)


def _number(x: float) -> str:
    if x == SEED_MAX:
        return "2^63 - 1"
    return str(int(x)) if float(x).is_integer() else repr(x)


def at_least(low: float, what: str = "") -> Interval:
    return Interval(low=low, what=what)


def positive(what: str = "") -> Interval:
    return Interval(low=0, open_low=True, what=what)


COUNT = at_least(1, "a count")
ANY = Interval(what="finite")
DB_GAIN = Interval(-100, 100, what="dB")  # beyond +-100 dB a gain is a typo, and 10^(x/10) overflows
DB_LOSS = Interval(0, 1000, what="dB of loss")  # 1000 dB already underflows every precision
TOLERANCE = Interval(0, 1, what="a relative change")

RANGES: dict[type, dict[str, Interval]] = {
    s.RootConfig: {
        "hop": at_least(0, "RISs in the chain; 0 = none"),
        "pt": positive("transmit power in W"),
        "distance": positive("BS to users in m"),
        "seed": Interval(0, SEED_MAX, what="numpy and torch seeds, stored in int64 columns"),
        "antennas": COUNT,
        "users": COUNT,
        "elements": COUNT,
        "csi_error": at_least(0, "error variance relative to each link's mean power"),
    },
    s.SystemConfig: {
        "antennas": COUNT,
        "users": COUNT,
        "elements": COUNT,
        "hop": at_least(0, "RISs in the chain"),
        "pt_w": positive("W"),
        "frequency_hz": positive("Hz"),
        "bandwidth_hz": positive("Hz"),
        "bs_spacing_wavelengths": positive("wavelengths"),
        "ris_spacing_wavelengths": positive("wavelengths"),
        "bs_antenna_gain_dbi": DB_GAIN,
        "user_antenna_gain_dbi": DB_GAIN,
        "ris_element_gain_dbi": DB_GAIN,
        "noise_figure_db": Interval(0, 100, what="dB; a noise figure is never negative"),
        "noise_temperature_k": positive("K"),
    },
    s.AtmosphereConfig: {
        "temperature_k": positive("K"),
        "pressure_hpa": positive("hPa"),
        "water_vapour_g_m3": at_least(0, "g/m^3"),
    },
    s.ScenarioConfig: {
        "distance_m": positive("m"),
        "user_half_width_m": at_least(0, "m"),
        "ris_offset_m": positive("m"),
        "first_ris_x_m": ANY,
        "first_ris_y_m": ANY,
        "max_ris": COUNT,
        "last_ris_x_m": positive("m"),
        "user_clutter_db_per_m": Interval(0, 100, what="dB/m"),
        "direct_blockage_db": DB_LOSS,
    },
    s.LosConfig: {"k_factor_db": DB_GAIN},
    s.MultirayConfig: {
        "rays": at_least(0, "NLOS rays"),
        "reflection_loss_db": DB_LOSS,
        "scatter_margin_m": at_least(0, "m"),
    },
    s.ManifoldConfig: {
        "max_iterations": COUNT,
        "tolerance": TOLERANCE,
        "restarts": COUNT,
        "phase_steps": COUNT,
        "wmmse_steps": COUNT,
        "step_rad": Interval(0, math.pi, open_low=True, what="rad"),
    },
    s.AoConfig: {
        "randomizations": COUNT,
        "max_iterations": COUNT,
        "tolerance": TOLERANCE,
        "phase_sweeps": COUNT,
        "wmmse_steps": COUNT,
        "wmmse_start_steps": at_least(0, "WMMSE updates"),
        "refinements": at_least(0, "alternations"),
        "sdr_eps": Interval(0, 1, open_low=True, what="SCS tolerance"),
        "gain_sdr_eps": Interval(0, 1, open_low=True, what="SCS tolerance"),
        "gain_sdr_max_iters": COUNT,
    },
    s.DdpgConfig: {
        "gamma": Interval(0, 1, open_high=True, what="discount"),
        "actor_lr": positive("learning rate"),
        "critic_lr": positive("learning rate"),
        "tau": Interval(0, 1, open_low=True, what="soft-update rate"),
        "decay": Interval(0, 1, open_high=True, what="decay rate"),
        "buffer_size": COUNT,
        "batch_size": COUNT,
        "target_every": COUNT,
        "noise_std": at_least(0, "standard deviation"),
        "noise_decay": at_least(0, "factor per episode"),
        "penalty": at_least(0, "weight"),
        "warmup": at_least(0, "transitions"),
        "steps_per_episode": COUNT,
        "wmmse_steps": at_least(0, "WMMSE updates"),
        "residual_scale": at_least(0, "move size (0: absolute actions)"),
        "anchor_scale": positive("bias scale"),
        "target_noise_std": at_least(0, "standard deviation"),
        "target_noise_clip": at_least(0, "clip"),
        "policy_delay": COUNT,
        "updates_per_step": COUNT,
    },
    s.EsConfig: {
        "population": Interval(2, 65536, what="perturbed actions per step, even"),
        "sigma_rad": Interval(0, math.pi, open_low=True, what="rad"),
        "lr_rad": Interval(0, math.pi, open_low=True, what="rad"),
        "evaluations": COUNT,
        "wmmse_steps": at_least(0, "WMMSE updates"),
        "refresh": Interval(0, 1, open_high=True, what="share of the power"),
    },
    s.ProfileConfig: {
        "realizations": COUNT,
        "episodes": COUNT,
        "steps_per_episode": COUNT,
        "checkpoint_every": COUNT,
    },
    s.RisConfig: {
        "phase_bits": Interval(1, 16, what="bits; null = continuous"),
        "local_search_sweeps": COUNT,
    },
    s.JoblibLauncherConfig: {"n_jobs": COUNT},
    s.SubmititLocalLauncherConfig: {"n_jobs": COUNT, "timeout_min": at_least(1, "minutes")},
    s.SlurmLauncherConfig: {
        "timeout_min": at_least(1, "minutes"),
        "gpus_per_node": at_least(0, "GPUs"),
        "cpus_per_task": COUNT,
        "mem_gb": at_least(1, "GB"),
        "array_parallelism": COUNT,
        "jobs_per_task": COUNT,
    },
}

# Path keys: checked for an empty or blank value here; files are checked where they are read.
PATH_KEYS: dict[type, tuple[str, ...]] = {s.RootConfig: ("output_dir", "channel_file"), s.DdpgConfig: ("checkpoint",)}


def numeric_fields(schema: type) -> list[tuple[str, bool]]:
    """(name, is_integer) of `schema`'s int and float fields (optional ones included)."""
    hints = typing.get_type_hints(schema)
    found = []
    for f in fields(schema):
        hint = hints[f.name]
        args = set(typing.get_args(hint)) if typing.get_origin(hint) in (typing.Union, types.UnionType) else {hint}
        if bool in args:
            continue
        if int in args or float in args:
            found.append((f.name, float not in args))
    return found


def _nested(schema: type, prefix: str = "") -> dict[type, str]:
    """Each dataclass schema reachable from `schema` through its fields, with the key prefix a user types."""
    found = {schema: prefix}
    for name, hint in typing.get_type_hints(schema).items():
        if is_dataclass(hint):
            found.update(_nested(hint, f"{prefix}{name}."))  # type: ignore[arg-type]
    return found


def all_schemas() -> list[type]:
    """Every schema of the config and the sweep launchers."""
    return list(_prefixes())


def check_ranges(obj: Any, prefix: str = "") -> None:
    """Refuse the first int or float value of `obj` (a config dataclass, walked recursively) outside its range."""
    table = RANGES.get(type(obj), {})
    integer = dict(numeric_fields(type(obj)))
    for f in fields(obj):
        value = getattr(obj, f.name)
        key = f"{prefix}{f.name}"
        if is_dataclass(value):
            check_ranges(value, f"{key}.")
        elif f.name in table and value is not None:
            interval = table[f.name]
            if isinstance(value, bool) or not interval.contains(value):
                raise RistoolError(f"{key}: expected {interval.describe(integer[f.name])}, got {value!r}")
        elif f.name in PATH_KEYS.get(type(obj), ()) and value is not None and not str(value).strip():
            raise RistoolError(f"{key}: expected a path or null, got {value!r}")


def _prefixes() -> dict[type, str]:
    """Where each schema sits in the config, as the key prefix a user types: the root's nested schemas
    (`system.atmosphere.`), then each group option's (`method.(ddpg, ddpg_hybrid) `) and each launcher's."""
    where = _nested(s.RootConfig)
    for group, options in s.GROUP_OPTION_SCHEMAS.items():
        for schema in dict.fromkeys(options.values()):  # one schema may serve several options (ddpg, ddpg_hybrid)
            names = ", ".join(name for name, other in options.items() if other is schema)
            where[schema] = f"{group}.({names}) "
    where.update({schema: f"launcher.({name}) " for name, schema in s.LAUNCHER_SCHEMAS.items()})
    return where


def markdown_table() -> str:
    """The table of docs/keys.md: every numeric key of every schema and its range."""
    lines = ["| key | range |", "| --- | --- |"]
    prefixes = _prefixes()
    for schema in all_schemas():
        integer = dict(numeric_fields(schema))
        prefix = prefixes[schema]
        group, _, option = prefix.partition("(")
        for name, interval in RANGES.get(schema, {}).items():
            key = f"`{group}{name}`" + (f" ({option.split(')')[0]})" if option else "")
            lines.append(f"| {key} | {interval.describe(integer[name])} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown_table())
