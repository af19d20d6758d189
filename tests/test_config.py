"""Every config composes; the schemas refuse unknown keys and wrong types by name; top-level keys reach the groups."""

from __future__ import annotations

import itertools

import pytest

from ristool.config.compose import group_options, load_config, to_yaml
from ristool.config.ranges import RANGES, all_schemas, markdown_table, numeric_fields
from ristool.config.schema import GROUP_OPTION_SCHEMAS, LosConfig, RandomConfig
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


def test_every_combination_of_options_composes():
    groups = group_options()
    names = list(groups)
    for choice in itertools.product(*(groups[n] for n in names)):
        cfg = load_config([f"{n}={o}" for n, o in zip(names, choice, strict=True)])
        assert cfg.method.name == choice[names.index("method")]
        assert cfg.channel.name == choice[names.index("channel")]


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
        (["method=nope"], r"method=nope: unknown method; expected one of: ao, ddpg, ddpg_hybrid, manifold, random, zf"),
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


def test_every_numeric_key_of_every_schema_has_one_range():
    missing = [
        f"{schema.__name__}.{name}"
        for schema in all_schemas()
        for name, _ in numeric_fields(schema)
        if name not in RANGES.get(schema, {})
    ]
    assert missing == []
    stale = [
        f"{schema.__name__}.{name}"
        for schema, table in RANGES.items()
        for name in table
        if name not in dict(numeric_fields(schema))
    ]
    assert stale == []


def test_the_key_table_in_the_docs_is_current():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "keys.md").read_text()
    assert markdown_table() in text, "regenerate with: python -m ristool.config.ranges"
