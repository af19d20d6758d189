"""Every config composes; the schemas refuse unknown keys and wrong types by name; top-level keys reach the groups."""

from __future__ import annotations

import dataclasses
import itertools
from enum import Enum
from pathlib import Path
from typing import Any

import pytest
from omegaconf import MISSING, OmegaConf

from ristool.config import keys
from ristool.config.compose import group_options, load_config, to_yaml
from ristool.config.keys import undeclared
from ristool.config.ranges import all_schemas, markdown_table
from ristool.config.schema import GROUP_OPTION_SCHEMAS, LAUNCHER_SCHEMAS, LosConfig, RandomConfig, RootConfig
from ristool.errors import RistoolError


def test_the_groups_the_interface_names_exist():
    groups = group_options()
    assert {"fig2", "fig3"} <= set(groups["system"])
    assert {"rayleigh", "los", "multiray"} <= set(groups["channel"])
    assert {"zf", "random", "ao", "manifold", "ddpg"} <= set(groups["method"])
    assert {"quick", "paper"} <= set(groups["profile"])
    assert groups["scenario"]
    for group, schemas in GROUP_OPTION_SCHEMAS.items():
        assert set(groups[group]) == set(schemas), group


def _composes(names: list[str], choice: tuple[str, ...]) -> None:
    cfg = load_config([f"{n}={o}" for n, o in zip(names, choice, strict=True)])
    for group, option in zip(names, choice, strict=True):
        assert getattr(cfg, group).name == option, (group, option)


def _pairs(names: list[str], choice: tuple[str, ...]) -> set[tuple[tuple[str, str], tuple[str, str]]]:
    return set(itertools.combinations(zip(names, choice, strict=True), 2))


def covering_choices(groups: dict[str, list[str]]) -> list[tuple[str, ...]]:
    """Combinations of one option per group in which every option of every group meets every option of every
    other group at least once (a pairwise covering set, picked greedily from the product in its order)."""
    names = list(groups)
    product = list(itertools.product(*(groups[n] for n in names)))
    uncovered = set().union(*(_pairs(names, choice) for choice in product))
    chosen = []
    while uncovered:
        best = max(product, key=lambda choice: len(_pairs(names, choice) & uncovered))
        chosen.append(best)
        uncovered -= _pairs(names, best)
    return chosen


def test_every_pair_of_options_composes():
    """Each option of each group with each option of every other group (every conflict between two options);
    the whole product, every combination of all groups at once, is the slow test below."""
    groups = group_options()
    names = list(groups)
    choices = covering_choices(groups)
    assert set().union(*(_pairs(names, c) for c in choices)) == set().union(
        *(_pairs(names, c) for c in itertools.product(*groups.values()))
    )
    for choice in choices:
        _composes(names, choice)


@pytest.mark.slow
def test_every_combination_of_options_composes():
    groups = group_options()
    names = list(groups)
    for choice in itertools.product(*(groups[n] for n in names)):
        _composes(names, choice)


def test_top_level_keys_are_interpolated_into_the_groups():
    cfg = load_config(["hop=3", "pt=2.5", "distance=4", "antennas=6", "users=5", "elements=32"])
    assert (cfg.system.hop, cfg.system.pt_w, cfg.scenario.distance_m) == (3, 2.5, 4.0)
    assert (cfg.system.antennas, cfg.system.users, cfg.system.elements) == (6, 5, 32)


def test_the_papers_two_settings():
    fig2, fig3 = load_config(["system=fig2"]), load_config(["system=fig3"])
    assert (fig2.system.antennas, fig2.system.elements, fig2.system.pt_w, fig2.system.hop) == (8, 128, 10.0, 2)
    assert (fig3.system.antennas, fig3.system.users, fig3.system.elements, fig3.system.hop) == (8, 4, 64, 2)
    for cfg in (fig2, fig3):
        assert cfg.system.frequency_hz == 0.12e12 and cfg.system.bandwidth_hz == 12e9
        assert cfg.system.ris_spacing_wavelengths == 2.0


def test_group_schemas_are_typed():
    cfg = load_config(["method=random", "method.precoder=rzf", "channel=los", "channel.k_factor_db=3"])
    assert isinstance(cfg.method, RandomConfig) and cfg.method.precoder.value == "rzf"
    assert isinstance(cfg.channel, LosConfig) and cfg.channel.k_factor_db == 3.0


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            ["method=nope"],
            r"method=nope: unknown method; expected one of: ao, ddpg, ddpg_hybrid, es, manifold, random, unfolded, zf",
        ),
        (["system=fig9"], r"system=fig9: unknown system"),
        (["nope=1"], r"nope: unknown config key"),
        (["system.nope=1"], r"system.nope: unknown config key"),
        (["method.power_allocation=greedy"], r"method.power_allocation"),
        (["pt=lots"], r"^pt: .*could not be converted to Float"),
        (["hop=two"], r"^hop: "),
        (["device=gpu"], r"^device: "),
        (["pt=0"], r"^pt: expected a finite number > 0 \(transmit power in W\), got 0.0"),
        (["distance=-3"], r"^distance: expected a finite number > 0"),
        (["system.bandwidth_hz=0"], r"system.bandwidth_hz: expected a finite number > 0 \(Hz\)"),
        (["system.frequency_hz=-1"], r"system.frequency_hz: expected a finite number > 0"),
        (["hop=-1"], r"^hop: expected an integer >= 0"),
        (["hop=99"], r"^hop: expected at most the 64 RISs"),
        (["scenario.user_hops=[1]"], r"scenario.user_hops: expected a list of 8"),
        (["pt"], r"override 'pt': expected key=value"),
        (["output_dir=/tmp/a=b"], r"override 'output_dir=/tmp/a=b': not valid override syntax .* quote a value"),
    ],
)
def test_bad_overrides_are_refused_by_name(overrides, message):
    with pytest.raises(RistoolError, match=message) as info:
        load_config(overrides)
    assert "\n" not in str(info.value)


def test_resolved_yaml_has_no_interpolations_left():
    text = to_yaml(load_config(["pt=3"]))
    assert "${" not in text and "pt_w: 3.0" in text


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["seed=-1"], "seed"),
        (["seed=9223372036854775808"], "seed"),
        (["pt=nan"], "pt"),
        (["distance=inf"], "distance"),
        (["csi_error=-0.1"], "csi_error"),
        (["system.noise_figure_db=3083"], "system.noise_figure_db"),
        (["system.noise_figure_db=-1"], "system.noise_figure_db"),
        (["system.atmosphere.water_vapour_g_m3=-1"], "system.atmosphere.water_vapour_g_m3"),
        (["scenario.user_clutter_db_per_m=1e400"], "scenario.user_clutter_db_per_m"),
        (["ris.phase_bits=0"], "ris.phase_bits"),
        (["ris.phase_bits=17"], "ris.phase_bits"),
        (["profile.realizations=0"], "profile.realizations"),
        (["channel=multiray", "channel.rays=-1"], "channel.rays"),
        (["method=manifold", "method.step_rad=4"], "method.step_rad"),
        (["method=manifold", "method.tolerance=-1e-3"], "method.tolerance"),
        (["method=ao", "method.sdr_eps=0"], "method.sdr_eps"),
        (["method=ddpg", "method.gamma=1"], "method.gamma"),
        (["method=ddpg", "method.tau=0"], "method.tau"),
        (["method=ddpg", "method.actor_lr=0"], "method.actor_lr"),
        (["method=ddpg", "method.batch_size=0"], "method.batch_size"),
        (["method=ddpg", "method.buffer_size=8", "method.batch_size=16"], "method.buffer_size"),
        (["method=ddpg", "method.checkpoint= "], "method.checkpoint"),
    ],
)
def test_values_outside_their_range_are_refused_by_name(overrides, key):
    with pytest.raises(RistoolError, match=rf"^{key}: expected ") as info:
        load_config(overrides)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "overrides",
    [
        ["seed=9223372036854775807"],
        ["seed=0", "csi_error=0", "hop=0"],
        ["ris.phase_bits=1"],
        ["ris.phase_bits=16"],
        ["method=ddpg", "method.gamma=0", "method.tau=1", "method.warmup=0"],
        ["system.noise_figure_db=0", "scenario.user_half_width_m=0"],
    ],
)
def test_values_at_the_edge_of_their_range_are_accepted(overrides):
    load_config(overrides)


def test_every_key_of_every_schema_declares_its_meaning_and_every_numeric_one_its_range():
    schemas = all_schemas()
    assert set(LAUNCHER_SCHEMAS.values()) <= set(schemas)
    assert {schema for options in GROUP_OPTION_SCHEMAS.values() for schema in options.values()} <= set(schemas)
    assert [problem for schema in schemas for problem in undeclared(schema)] == []


def test_a_key_without_its_range_or_its_meaning_is_caught():
    """The check above on a schema written to fail it."""

    @dataclasses.dataclass
    class Bad:
        count: int = 3  # no range, no meaning
        ratio: float | None = keys.key(None, "a ratio")  # no range
        flag: bool = keys.key(False, "", keys.Interval(0, 1))  # a range on a bool, no meaning
        fine: int = keys.key(1, "a count", keys.COUNT)

    assert undeclared(Bad) == [
        "Bad.count: no meaning",
        "Bad.count: an int or float key without a range",
        "Bad.ratio: an int or float key without a range",
        "Bad.flag: no meaning",
        "Bad.flag: a range on a key that is neither int nor float",
    ]


def test_the_key_table_in_the_docs_is_current():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "keys.md").read_text()
    assert markdown_table() in text, "regenerate with: python -m ristool.config.ranges"


# ---- each value declared once: the schemas hold the values, conf/ only what differs from them -----------------

CONF = Path(__file__).resolve().parents[1] / "conf"


def _declared(schema: type) -> dict[str, Any]:
    """A schema's defaults read from its dataclass fields (MISSING for a field that has none)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(schema):
        if f.default is not dataclasses.MISSING:
            value = f.default
        elif f.default_factory is not dataclasses.MISSING:
            value = f.default_factory()
        else:
            value = MISSING
        if dataclasses.is_dataclass(value):
            value = _declared(type(value))
        out[f.name] = value.value if isinstance(value, Enum) else value
    return out


def _leaves(node: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for key, value in node.items():
        if isinstance(value, dict):
            out += _leaves(value, f"{prefix}{key}.")
        else:
            out.append((f"{prefix}{key}", value))
    return out


def _at(node: Any, path: str) -> Any:
    for part in path.split("."):
        node = node.get(part, MISSING) if isinstance(node, dict) else MISSING
    return node


def _merged(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _file(path: Path) -> tuple[dict[str, Any], list[str], bool]:
    """(content without the defaults list, the defaults list's plain names, whether the package is _global_)."""
    text = path.read_text()
    content = OmegaConf.to_container(OmegaConf.load(path), resolve=False)  # YAML as Hydra reads it (1e-5 a float)
    assert isinstance(content, dict)
    defaults = [d for d in content.pop("defaults", []) if isinstance(d, str) and d != "_self_"]
    return content, defaults, "# @package _global_" in text


def _inherited(group: str, defaults: list[str], is_global: bool, conf: Path = CONF) -> dict[str, Any]:
    """What a file of `group` builds on before its own lines: the schema's defaults at its package, then the
    entries of its defaults list (a `base_<option>` is that option's schema; another name is that file)."""
    root = _declared(RootConfig)
    if group == "launcher":
        node: dict[str, Any] = {}
    elif is_global:
        node = root
    else:
        node = root.get(group) if isinstance(root.get(group), dict) else {}
    for name in defaults:
        if name.startswith("base_"):
            node = _merged(node, _declared(GROUP_OPTION_SCHEMAS[group][name.removeprefix("base_")]))
        else:
            content, parents, parent_global = _file(conf / group / f"{name}.yaml")
            node = _merged(_inherited(group, parents, parent_global, conf), content)
    return node


def _repeated(path: Path) -> list[str]:
    """The keys of conf file `path` (in `conf/GROUP/`) whose value equals the one it builds on."""
    group = path.parent.name
    content, defaults, is_global = _file(path)
    inherited = _inherited(group, defaults, is_global, path.parent.parent)
    if group == "launcher":
        inherited = _merged(_declared(LAUNCHER_SCHEMAS[path.stem]), inherited)
    return [key for key, value in _leaves(content) if _at(inherited, key) == value]


def _links() -> set[str]:
    """The keys conf/config.yaml links to a top-level key (system.antennas, scenario.distance_m, ...)."""
    return {key for key, _ in _leaves(_file(CONF / "config.yaml")[0])}


def _conf_files() -> list[Path]:
    return sorted(CONF.glob("*/*.yaml"))


@pytest.mark.parametrize("path", _conf_files(), ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_a_conf_file_sets_only_what_differs_from_what_it_builds_on(path):
    repeated = _repeated(path)
    assert not repeated, f"{path.relative_to(CONF)} repeats the value it builds on: {', '.join(repeated)}"
    content, _, is_global = _file(path)
    package = "" if is_global else f"{path.parent.name}."
    cut = sorted({package + key for key, _ in _leaves(content)} & _links())
    assert not cut, f"{path.relative_to(CONF)} sets {', '.join(cut)}, which config.yaml links to a top-level key"


def test_the_root_config_holds_only_links_and_every_linked_field_has_no_value_of_its_own():
    content, defaults, _ = _file(CONF / "config.yaml")
    assert defaults[0] == "ristool_defaults"
    declared = _declared(RootConfig)
    links = _leaves(content)
    assert links, "config.yaml links the top-level keys to the groups"
    for key, value in links:
        assert isinstance(value, str) and value.startswith("${"), f"config.yaml sets {key} to a value: {value!r}"
        assert _at(declared, key) is MISSING, f"{key} is linked in config.yaml and has a default in the schema"


def test_a_field_without_a_default_is_always_linked():
    """A MISSING field is filled by one link, in config.yaml or in the one option file its schema serves, or it
    is an option's name, which each option file of the group sets to its own name."""
    linked = _links()
    names = set()
    for key, value in _leaves(_declared(RootConfig)):
        if value is MISSING and key.endswith(".name"):
            names.add(key.removesuffix(".name"))
        elif value is MISSING:
            assert key in linked, key
    assert names == {"system", "scenario", "profile"}
    for group in sorted(names):
        for option in group_options()[group]:
            assert getattr(load_config([f"{group}={option}"]), group).name == option, (group, option)
    ddpg = _file(CONF / "method" / "ddpg.yaml")[0]
    for name, value in _declared(GROUP_OPTION_SCHEMAS["method"]["ddpg"]).items():
        if value is MISSING:
            assert str(ddpg.get(name, "")).startswith("${"), f"method.{name}"


def test_fig3_is_fig2_with_the_papers_differences():
    content, defaults, _ = _file(CONF / "system" / "fig3.yaml")
    assert defaults == ["fig2"]
    assert dict(_leaves(content)) == {"pt": 5.0, "users": 4, "elements": 64, "system.name": "fig3"}


def test_a_repeated_value_is_caught(tmp_path):
    """The check above on files written to fail it: options that restate a schema default or their parent's."""
    (tmp_path / "method").mkdir()
    mine = tmp_path / "method" / "mine.yaml"
    mine.write_text("defaults:\n  - base_manifold\n  - _self_\nrestarts: 8\ntolerance: 1.0e-4\n")
    assert _repeated(mine) == ["restarts"]
    derived = tmp_path / "method" / "derived.yaml"
    derived.write_text("defaults:\n  - mine\n  - _self_\ntolerance: 1.0e-4\nstep_rad: 0.25\n")
    assert _repeated(derived) == ["tolerance"]


def test_the_channel_file_key_also_answers_to_its_former_name():
    assert load_config(["channels=a.npz"]).channel_file == "a.npz" == load_config(["channel_file=a.npz"]).channel_file
    assert load_config([]).channel_file is None


def test_a_kept_composition_follows_the_conf_files_and_the_file_system(tmp_path, monkeypatch):
    """load_config gives a kept composition again only while the conf folder is the same: an edited option file
    is composed afresh, the output_dir check reads the disk on every call, and a caller's change to the config it
    got does not reach the next caller."""
    import shutil

    from ristool.config.compose import config_dir

    conf = tmp_path / "conf"
    shutil.copytree(config_dir(), conf)
    monkeypatch.setenv("RISTOOL_CONF_DIR", str(conf))
    first = load_config(["system=fig3"])
    assert first.system.pt_w == 5.0
    first.system.pt_w = 99.0
    again = load_config(["system=fig3"])
    assert again.system.pt_w == 5.0
    again.system.pt_w = 98.0
    assert load_config(["system=fig3"]).system.pt_w == 5.0
    fig3 = conf / "system" / "fig3.yaml"
    fig3.write_text(fig3.read_text().replace("pt: 5.0", "pt: 7.0"))
    assert load_config(["system=fig3"]).system.pt_w == 7.0
    taken = tmp_path / "taken"
    assert load_config([f"output_dir={taken}"]).output_dir == str(taken)
    taken.write_text("a file now")
    with pytest.raises(RistoolError, match="output_dir: expected a folder or a path not there yet"):
        load_config([f"output_dir={taken}"])
