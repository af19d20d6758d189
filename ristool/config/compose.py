"""Compose the config with Hydra's compose API and check it against the schemas.

`load_config(overrides)` returns a typed `RootConfig` (plain dataclasses, no OmegaConf nodes), or raises
`RistoolError` with a one-line message naming the key and what was expected.
"""

from __future__ import annotations

import copy
import hashlib
import math
import os
import re
import types
import typing
from dataclasses import asdict, fields
from functools import cache
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import ConfigCompositionException, HydraException, MissingConfigException, OverrideParseException
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, MissingMandatoryValue, OmegaConfBaseException

from ristool.config.keys import range_of
from ristool.config.ranges import check_ranges
from ristool.config.schema import (
    GROUP_OPTION_SCHEMAS,
    LEARNERS,
    METHODS,
    PLUGINS,
    TRAIN_METHOD,
    DdpgConfig,
    EsConfig,
    LosConfig,
    RootConfig,
    UnfoldedConfig,
)
from ristool.errors import RistoolError

CONF_ENV = "RISTOOL_CONF_DIR"


def config_dir() -> Path:
    """The `conf/` folder: $RISTOOL_CONF_DIR if set, else the one beside the package (the repository's)."""
    if os.environ.get(CONF_ENV):
        path = Path(os.environ[CONF_ENV]).expanduser().resolve()
    else:
        path = Path(__file__).resolve().parents[2] / "conf"
    if not (path / "config.yaml").is_file():
        raise RistoolError(f"config folder {path}: no config.yaml there (set {CONF_ENV} to ristool's conf/)")
    return path


SWEEP_GROUPS = ("launcher",)  # read by `ristool sweep` itself, not part of a job's config


def group_options(sweep: bool = False) -> dict[str, list[str]]:
    """Each config group of a job's config in `conf/` and its options, e.g. {"method": ["random", "zf"], ...};
    with `sweep`, the groups of `ristool sweep` itself (launcher) instead."""
    root = config_dir()
    options = {
        group.name: sorted(p.stem for p in group.glob("*.yaml"))
        for group in sorted(root.iterdir())
        if group.is_dir() and any(group.glob("*.yaml")) and (group.name in SWEEP_GROUPS) == sweep
    }
    if "method" in options:  # the methods of installed plugins, whose option is their ConfigStore entry
        options["method"] = sorted({*options["method"], *PLUGINS.methods})
    return options


ROOT_BASE = "ristool_defaults"  # the first entry of conf/config.yaml's defaults list


def schema_defaults(schema: type) -> dict[str, Any]:
    """The default values a schema declares, as a plain dict (enums by value, a field without one as '???')."""
    node = OmegaConf.to_container(OmegaConf.structured(schema), enum_to_str=True)
    assert isinstance(node, dict)
    return node  # type: ignore[return-value]


def group_bases() -> dict[str, dict[str, type]]:
    """The ConfigStore entry that each option of a group with per-option schemas builds on: for the `method`
    group {"base_zf": ZfConfig, ..., "base_ddpg": DdpgConfig}, one per schema, named after its first option.
    `conf/method/zf.yaml` lists `base_zf` first in its defaults."""
    bases: dict[str, dict[str, type]] = {}
    for group, schemas in GROUP_OPTION_SCHEMAS.items():
        first: dict[type, str] = {}
        for option, schema in schemas.items():
            first.setdefault(schema, option)
        bases[group] = {f"base_{option}": schema for schema, option in first.items()}
    return bases


@cache
def _store_entries() -> tuple[tuple[str | None, str, dict[str, Any]], ...]:
    """(group, name, node) of every ConfigStore entry `store_schemas` makes, computed once."""
    entries: list[tuple[str | None, str, dict[str, Any]]] = [(None, ROOT_BASE, schema_defaults(RootConfig))]
    for group, bases in group_bases().items():
        entries += [(group, name, schema_defaults(schema)) for name, schema in bases.items()]
    # a plugin's method is an option of the method group without a file in conf/: its schema's defaults
    entries += [("method", name, schema_defaults(method.schema)) for name, method in PLUGINS.methods.items()]
    return tuple(entries)


def store_schemas() -> None:
    """Put the schemas' defaults into Hydra's ConfigStore: `ristool_defaults` (the whole `RootConfig`, the base of
    conf/config.yaml) and the per-option bases of `group_bases()`. The values stay untyped there: `validate`
    checks types afterwards, so that every error names its key the same way. Called before every composition:
    Hydra's launchers restore the store to its state at launch in each job."""
    store = ConfigStore.instance()
    for group, name, node in _store_entries():
        store.store(group=group, name=name, node=node)


def _one_line(message: str) -> str:
    return " ".join(message.split())


def _hydra_message(error: Exception, overrides: list[str]) -> str:
    """One line for a failed composition of `overrides`, from the facts Hydra's exception carries."""
    text = str(error)
    if isinstance(error, OverrideParseException):
        reason = _one_line(text.split("\n")[0])
        return (
            f"override {error.override!r}: not valid override syntax ({reason}); quote a value that holds "
            "'=', spaces or brackets, e.g. output_dir='runs/hop=2'"
        )
    if isinstance(error, MissingConfigException) and error.options is not None and error.missing_cfg_file:
        # a group's option that is not there: Hydra names the missing config `group/option`
        group, _, option = error.missing_cfg_file.partition("/")
        options = ", ".join(group_options().get(group, []))
        return f"{group}={option}: unknown {group}; expected one of: {options}"
    unknown = _unknown_key(error, overrides)
    if unknown is None:  # a group the defaults list does not hold (launcher=): Hydra says so in its text alone
        found = re.search(r"Could not override '([^']+)'", text)
        unknown = found.group(1) if found else None
    if unknown is not None:
        return f"{unknown}: unknown config key (run 'ristool <job> --help' for the keys and groups)"
    first = text.strip().splitlines()[0] if text.strip() else type(error).__name__
    return _one_line(first)


def _unknown_key(error: Exception, overrides: list[str]) -> str | None:
    """The key of the override `key=value` that Hydra could not apply because the config has no such key, or
    None. Hydra raises that as a `ConfigCompositionException` caused by OmegaConf's `ConfigAttributeError` or
    `ConfigKeyError`, whose `full_key` is the first part of the key that is not there (`system.nope` of
    `system.nope.x=1`); the key is that of the first plain override (neither `+`, `++` nor `~`) at or below it."""
    cause = error.__cause__
    if not isinstance(error, ConfigCompositionException) or not isinstance(
        cause, (ConfigAttributeError, ConfigKeyError)
    ):
        return None
    missing = str(getattr(cause, "full_key", "") or "")
    for override in OverridesParser.create().parse_overrides(overrides):
        key = override.key_or_group
        if override.package is None and (key == missing or key.startswith(f"{missing}.")):
            plain = not (override.is_add() or override.is_force_add() or override.is_delete())
            return key if plain else None
    return None


def _as_floats(value: Any, hint: Any) -> Any:
    """`value` (plain containers) with every int where `hint` asks for a float made that float."""
    if hint is float:
        return float(value) if isinstance(value, int) and not isinstance(value, bool) else value
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            value = _as_floats(value, arg)
        return value
    if origin is list and isinstance(value, list) and args:
        return [_as_floats(v, args[0]) for v in value]
    if origin is dict and isinstance(value, dict) and len(args) == 2:
        return {k: _as_floats(v, args[1]) for k, v in value.items()}
    return value


def _floats_where_asked(node: Any, schema: type) -> Any:
    """`node` with the ints of its dict-valued fields made floats where `schema` asks for floats: OmegaConf takes an
    int for a float field and in a list of floats, but not in a dict of lists (`channel.materials.concrete=[5,1]`
    was refused as 'Value 5 (int) is incompatible with type hint float')."""
    if not isinstance(node, DictConfig):
        return node
    for name, hint in typing.get_type_hints(schema).items():
        if typing.get_origin(hint) is not dict or name not in node or OmegaConf.is_missing(node, name):
            continue
        value = node[name]
        if isinstance(value, (DictConfig, ListConfig)):
            node[name] = _as_floats(OmegaConf.to_container(value, resolve=False), hint)
    return node


def _typed_node(node: Any, schema: type, where: str) -> Any:
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema), _floats_where_asked(node, schema))
    except OmegaConfBaseException as error:
        raise RistoolError(_schema_message(error, where)) from None
    return merged


def _schema_message(error: OmegaConfBaseException, where: str = "") -> str:
    key = getattr(error, "full_key", None) or ""
    full_key = ".".join(part for part in (where, str(key)) if part)
    message = _one_line(str(error).split("\n")[0])
    if "not in" in message and "Key" in message:
        return f"{full_key}: unknown config key"
    message = re.sub(r"\s*full_key:.*$", "", message)
    return f"{full_key}: {message}" if full_key else message


ALIASES = {"channels": "channel_file"}  # keys of earlier versions -> their names now; read by `current_name` alone


def current_name(key: str) -> str:
    """The name a key has now: `channel_file` for `channels` (an earlier version's name), else `key` itself."""
    return ALIASES.get(key, key)


def _unaliased(overrides: list[str]) -> list[str]:
    """`channels=x` -> `channel_file=x`, unless conf/config.yaml is of an earlier version and still declares
    `channels` (`validate` renames it there). A key given under both names is refused."""
    keys = [item.partition("=")[0].lstrip("+~") for item in overrides]
    for old in dict.fromkeys(keys):
        if current_name(old) != old and current_name(old) in keys:
            raise RistoolError(f"{old}: the former name of {current_name(old)}; give one of the two")
    declared = OmegaConf.load(config_dir() / "config.yaml")
    out = []
    for item in overrides:
        key, _, value = item.partition("=")
        renamed = current_name(key) != key and key not in declared
        out.append(f"{current_name(key)}={value}" if renamed else item)
    return out


OPEN_DICTS = ("channel.materials",)
"""Keys that hold a dict whose entries the user names (`channel.materials.concrete=[5.0,0.5]`): empty in the
schema, so that Hydra, in struct mode, would take an entry only with `+`; a plain override of one (or of the dict,
`channel.materials={concrete: [5.0,0.5]}`) is given to Hydra as `++` (add or replace)."""


def _open_dict_entries(overrides: list[str]) -> list[str]:
    """`channel.materials.concrete=v` -> `++channel.materials.concrete=v` (`OPEN_DICTS`); the rest as given."""
    out = []
    for item in overrides:
        key = item.partition("=")[0]
        opens = any(key == name or key.startswith(f"{name}.") for name in OPEN_DICTS)
        out.append(f"++{item}" if opens else item)
    return out


def compose_raw(overrides: list[str] | tuple[str, ...] = ()) -> DictConfig:
    """The composed (not yet validated) config, overrides applied (former names renamed, `current_name`)."""
    for item in overrides:
        if not isinstance(item, str) or "=" not in item or item.startswith("="):
            raise RistoolError(f"override {item!r}: expected key=value (for example pt=10)")
    overrides = _open_dict_entries(_unaliased(list(overrides)))
    groups = group_options()
    for item in overrides:
        key, _, value = item.partition("=")
        key = key.lstrip("+~")
        if key in groups and not re.fullmatch(r"[A-Za-z0-9_.-]+", value.strip()):
            raise RistoolError(
                f"{key}={value}: a config group takes one option name; expected one of: {', '.join(groups[key])}"
            )
    store_schemas()
    try:
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3", job_name="ristool"):
            return compose(config_name="config", overrides=list(overrides))
    except (HydraException, OmegaConfBaseException, ValueError) as error:
        raise RistoolError(_hydra_message(error, overrides)) from None
    except (TypeError, AttributeError, KeyError, IndexError) as error:  # Hydra's own, on odd override values
        raise RistoolError(
            f"overrides {' '.join(overrides)}: not understood ({type(error).__name__}: {error})"
        ) from None


def validate(raw: DictConfig) -> RootConfig:
    """Merge `raw` into the schemas, resolve interpolations and check values; returns plain dataclasses."""
    node = OmegaConf.create(OmegaConf.to_container(raw, resolve=False))
    assert isinstance(node, DictConfig)
    for old in [str(name) for name in node if current_name(str(name)) != name]:
        # a conf/ folder of an earlier version (RISTOOL_CONF_DIR) names the old key
        value = node.pop(old)
        if node.get(current_name(old)) is None:
            node[current_name(old)] = value
    groups: dict[str, Any] = {}
    for group, schemas in GROUP_OPTION_SCHEMAS.items():
        sub = node.pop(group, None)
        name = sub.get("name") if isinstance(sub, DictConfig) else None
        if name not in schemas:
            raise RistoolError(f"{group}.name: expected one of {', '.join(schemas)}, got {name!r}")
        groups[group] = (sub, schemas[name])
    try:
        OmegaConf.resolve(node)
    except OmegaConfBaseException as error:
        raise RistoolError(_schema_message(error)) from None
    cfg: RootConfig = _as_object(_typed_node(node, RootConfig, ""), "")
    top = OmegaConf.create(asdict(cfg))
    for group, (sub, schema) in groups.items():
        # group nodes may interpolate top-level keys: resolve them against the root
        holder = OmegaConf.merge(top, {group: sub})
        assert isinstance(holder, DictConfig)
        OmegaConf.resolve(holder)
        setattr(cfg, group, _as_object(_typed_node(holder[group], schema, group), group))
    check_values(cfg)
    return cfg


def _as_object(node: Any, where: str) -> Any:
    """The dataclass of a typed node; a key left without a value (a preset that does not set its `name`, an
    override `key=???`) is a `RistoolError` naming it."""
    try:
        return OmegaConf.to_object(node)
    except MissingMandatoryValue as error:
        key = ".".join(part for part in (where, str(getattr(error, "full_key", "") or "")) if part)
        group = key.split(".")[0]
        hint = f"every option file of {group} sets it" if key.endswith(".name") else "give it a value"
        raise RistoolError(f"{key}: no value ({hint}, e.g. {key}=...)") from None
    except OmegaConfBaseException as error:
        raise RistoolError(_schema_message(error, where)) from None


def load_config(overrides: list[str] | tuple[str, ...] = (), job: str = "evaluate") -> RootConfig:
    """Compose `conf/config.yaml` with `overrides` and return the checked, typed config. For `job="train"` the
    method defaults to `TRAIN_METHOD` (`method=ddpg`) and must run the agent (`require_learner`).

    A composition is kept (`_COMPOSED`) and given again as a copy while the conf folder, its files and the
    overrides are the same; the checks that read the file system (`check_values`) run on every call."""
    if job == "train":
        overrides = [f"method={TRAIN_METHOD}", *overrides]
    key = _composition_key(overrides)
    if key is not None and key in _COMPOSED:
        cfg = copy.deepcopy(_COMPOSED[key])
        check_values(cfg)
    else:
        cfg = validate(compose_raw(overrides))
        if key is not None:
            _COMPOSED[key] = copy.deepcopy(cfg)
    if job == "train":
        require_learner(cfg)
    return cfg


_COMPOSED: dict[tuple[Any, ...], RootConfig] = {}  # load_config's compositions by _composition_key
_RESOLVER_CALL = re.compile(r"\$\{[^}]*:")  # ${oc.env:HOME}, ${now:...}: a value that may differ between calls


def _composition_key(overrides: list[str] | tuple[str, ...]) -> tuple[Any, ...] | None:
    """What a composition depends on: the conf folder, the names and contents of its files, the plugins' methods
    and the overrides; None (compose afresh) where an override or a conf file calls a resolver, whose value may
    change from one call to the next, or for an override that is not a string."""
    if not all(isinstance(item, str) for item in overrides) or any(_RESOLVER_CALL.search(i) for i in overrides):
        return None
    try:
        root = config_dir()
        digest = hashlib.sha256()
        for path in sorted(root.rglob("*.yaml")):
            text = path.read_bytes()
            if _RESOLVER_CALL.search(text.decode(errors="replace")):
                return None
            digest.update(f"{path.relative_to(root)}\0{len(text)}\0".encode() + text)
    except (OSError, RistoolError):
        return None
    return (str(root), digest.hexdigest(), tuple(sorted(PLUGINS.methods)), tuple(overrides))


def require_learner(cfg: RootConfig) -> None:
    """Refuse a method that `ristool train` cannot train (one that does not learn), by name."""
    if cfg.method.name not in LEARNERS:
        options = " or ".join(f"method={name}" for name in LEARNERS)
        raise RistoolError(f"method={cfg.method.name}: train trains a learner; expected {options}")


def _require(condition: bool, key: str, expected: str, value: Any) -> None:
    if not condition:
        raise RistoolError(f"{key}: expected {expected}, got {value!r}")


def check_values(cfg: RootConfig) -> None:
    """Every key's range (declared beside its field in `schema.py`, checked by `ranges.check_ranges`), then the
    checks that join several keys. Raises `RistoolError` naming the key."""
    check_ranges(cfg)
    _require(
        cfg.output_dir is None or not Path(cfg.output_dir).exists() or Path(cfg.output_dir).is_dir(),
        "output_dir",
        "a folder or a path not there yet, not a file",
        cfg.output_dir,
    )
    _require(
        cfg.channel_file is None or cfg.profile.first_realization == 0,
        "profile.first_realization",
        "0 with channel_file (a channel file's realizations are read whole)",
        cfg.profile.first_realization,
    )
    s, sc = cfg.system, cfg.scenario
    _require(
        s.ris_rows is None or s.elements % s.ris_rows == 0,
        "system.ris_rows",
        f"a divisor of elements={s.elements} (rows x columns = N_i)",
        s.ris_rows,
    )
    _require(
        s.hop <= sc.max_ris,
        "hop",
        f"at most the {sc.max_ris} RISs that scenario {sc.name} deploys (scenario.max_ris)",
        s.hop,
    )
    if sc.user_hops is not None:
        _require(
            len(sc.user_hops) == s.users,
            "scenario.user_hops",
            f"a list of {s.users} hop counts",
            sc.user_hops,
        )
        _require(
            all(0 <= h <= s.hop for h in sc.user_hops),
            "scenario.user_hops",
            f"hop counts in 0..{s.hop}",
            sc.user_hops,
        )
    method = cfg.method
    if isinstance(method, EsConfig):
        _require(method.population % 2 == 0, "method.population", "an even count (antithetic pairs)", method.population)
    if isinstance(method, (DdpgConfig, EsConfig, UnfoldedConfig)):
        classical = [name for name in METHODS if name not in LEARNERS]
        _require(
            method.reference is None or method.reference in classical,
            "method.reference",
            f"null or one of {', '.join(classical)}",
            method.reference,
        )
    if isinstance(method, UnfoldedConfig):
        options = GROUP_OPTION_SCHEMAS["channel"]
        _require(
            method.train_channels is None
            or (len(method.train_channels) > 0 and set(method.train_channels) <= set(options)),
            "method.train_channels",
            f"null or a non-empty list of {', '.join(options)}",
            method.train_channels,
        )
        check_k_factors(cfg, method)
        for name, unit in (("train_distances_m", "m"), ("train_pt_w", "W")):
            values = getattr(method, name)
            _require(
                values is None or (len(values) > 0 and all(math.isfinite(v) and v > 0 for v in values)),
                f"method.{name}",
                f"null or a non-empty list of finite values > 0 {unit}",
                values,
            )
    if isinstance(method, DdpgConfig):
        _require(
            method.buffer_size >= method.batch_size,
            "method.buffer_size",
            "at least method.batch_size",
            method.buffer_size,
        )
        _require(
            len(method.hidden) == 2 and min(method.hidden) >= 1, "method.hidden", "two positive widths", method.hidden
        )
    check_motion(cfg)


def check_k_factors(cfg: RootConfig, method: UnfoldedConfig) -> None:
    """`method.train_k_factors_db`: each K factor in `channel.k_factor_db`'s range (declared once, on `LosConfig`),
    and a pool that holds a los model for them to spread (a list it would leave unused is refused)."""
    k_factors = method.train_k_factors_db
    if k_factors is None:
        return
    k_range = range_of(next(f for f in fields(LosConfig) if f.name == "k_factor_db"))
    assert k_range is not None
    _require(
        len(k_factors) > 0 and all(k_range.contains(k) for k in k_factors),
        "method.train_k_factors_db",
        f"null or a non-empty list of K factors, each {k_range.describe(False)}, as channel.k_factor_db",
        k_factors,
    )
    rician = [name for name, schema in GROUP_OPTION_SCHEMAS["channel"].items() if schema is LosConfig]
    pool = method.train_channels or [cfg.channel.name]
    if not set(pool) & set(rician):
        models = " or ".join(rician)
        given = (
            f"method.train_channels=[{', '.join(pool)}] (no {models} model in the pool"
            if method.train_channels
            else f"channel={cfg.channel.name} and method.train_channels=null (the pool is {cfg.channel.name} alone"
        )
        raise RistoolError(
            f"method.train_k_factors_db: expected null with {given}, and the K factors spread only a {models} "
            f"model: add {models} to method.train_channels), got {k_factors!r}"
        )


def check_motion(cfg: RootConfig) -> None:
    """The keys of a moving evaluation (`speed_m_s`): a latency that lands within the sequence, a warm start only
    for a method that takes one, no user slots, no channel file (the sequence is drawn); without a speed, neither a
    latency nor a warm start (each would be ignored)."""
    motion = cfg.motion
    if cfg.speed_m_s is None:
        _require(
            cfg.latency_ms is None, "latency_ms", "null unless speed_m_s is set (a moving evaluation)", cfg.latency_ms
        )
        _require(
            not motion.warm_start,
            "motion.warm_start",
            "false unless speed_m_s is set (a moving evaluation)",
            motion.warm_start,
        )
        return
    _require(
        motion.interval_ms <= motion.duration_ms,
        "motion.interval_ms",
        f"at most motion.duration_ms={motion.duration_ms} (one step of the sequence)",
        motion.interval_ms,
    )
    _require(
        cfg.latency_ms is None or cfg.latency_ms < motion.duration_ms,
        "latency_ms",
        f"a latency shorter than the sequence (motion.duration_ms={motion.duration_ms} ms), so that a decision lands",
        cfg.latency_ms,
    )
    name = cfg.method.name
    warm = [n for n, m in METHODS.items() if m.warm_start]
    _require(
        not motion.warm_start or METHODS[name].warm_start,
        "motion.warm_start",
        f"false for method={name}, which has no warm start (it has: {', '.join(warm)})",
        motion.warm_start,
    )
    _require(
        cfg.channel_file is None, "channel_file", "null with speed_m_s (the moving sequence is drawn)", cfg.channel_file
    )
    s = cfg.system
    _require(
        s.users <= s.antennas or s.scheduling.value == "none",
        "speed_m_s",
        f"null with users={s.users} > antennas={s.antennas} in user slots (system.scheduling=round_robin)",
        cfg.speed_m_s,
    )


def to_yaml(cfg: RootConfig) -> str:
    """The resolved config as YAML (enums as their values)."""
    return OmegaConf.to_yaml(OmegaConf.structured(cfg))
