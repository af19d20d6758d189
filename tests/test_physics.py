"""Large-scale gains against the reference numbers of the physics notes, and the RIS cascade against Tang et al."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from ristool.physics.absorption import Atmosphere, absorption_coefficient_per_m, specific_attenuation_db_km
from ristool.physics.link_budget import (
    coherence_time_s,
    link_gain,
    ris_element_gain,
    spreading_gain,
    thermal_noise_w,
    wavelength_m,
)

F_HZ = 0.12e12
# The mean annual global reference atmosphere of ITU-R P.835 at sea level, for which the physics notes give P.676's
# numbers (written out here, not read from ristool's defaults).
REFERENCE = Atmosphere(temperature_k=288.15, pressure_hpa=1013.25, water_vapour_g_m3=7.5)


def test_wavelength_at_120_ghz():
    assert wavelength_m(F_HZ) == pytest.approx(2.498e-3, abs=1e-6)


def test_coherence_time_of_a_walking_user_at_120_ghz():
    # Doppler spread v / lambda: 400 Hz at 1 m/s; Clarke's T_c = 0.423 / f_D
    assert coherence_time_s(F_HZ, 1.0) == pytest.approx(0.423 / 400.28, rel=1e-4)
    assert coherence_time_s(F_HZ, 1.0) == pytest.approx(1.057e-3, rel=1e-3)
    assert coherence_time_s(F_HZ, 3.0) == pytest.approx(0.352e-3, rel=1e-3)


@pytest.mark.parametrize("distance_m, loss_db", [(1, 74.03), (2, 80.05), (10, 94.03), (20, 100.05)])
def test_spreading_loss(distance_m, loss_db):
    assert -10 * math.log10(spreading_gain(distance_m, F_HZ)) == pytest.approx(loss_db, abs=0.01)


def test_p676_specific_attenuation_at_120_ghz():
    oxygen, water = specific_attenuation_db_km(F_HZ, REFERENCE)
    assert oxygen == pytest.approx(0.880, abs=0.002)
    assert water == pytest.approx(0.625, abs=0.002)
    assert oxygen + water == pytest.approx(1.505, abs=0.003)


def test_p676_at_300_ghz_is_water_dominated():
    oxygen, water = specific_attenuation_db_km(300e9, REFERENCE)
    assert oxygen + water == pytest.approx(5.20, abs=0.02)
    assert water > 10 * oxygen


def test_absorption_over_20_m_is_tiny_and_grows_with_humidity():
    k = absorption_coefficient_per_m(F_HZ, REFERENCE)
    assert -10 * math.log10(math.exp(-k * 20)) == pytest.approx(1.505 * 0.02, abs=1e-3)
    assert absorption_coefficient_per_m(F_HZ, dataclasses.replace(REFERENCE, water_vapour_g_m3=20.0)) > k


def test_thermal_noise_over_12_ghz():
    noise_dbm = 10 * math.log10(thermal_noise_w(12e9, 0.0, 290.0) / 1e-3)
    assert noise_dbm == pytest.approx(-73.2, abs=0.05)
    assert 10 * math.log10(thermal_noise_w(12e9, 10.0) / thermal_noise_w(12e9, 0.0)) == pytest.approx(10.0)


def test_ris_cell_gain_at_two_wavelengths():
    assert 10 * math.log10(ris_element_gain(2.0)) == pytest.approx(17.0, abs=0.05)


def test_link_gain_combines_every_factor():
    k = absorption_coefficient_per_m(F_HZ, REFERENCE)
    beta = link_gain(10.0, F_HZ, k, gain_tx=2.0, gain_rx=3.0, clutter_db_per_m=0.5, extra_loss_db=4.0)
    expected_db = 10 * math.log10(6.0) - 94.03 - 1.505e-2 - 5.0 - 4.0
    assert 10 * math.log10(beta) == pytest.approx(expected_db, abs=0.01)


def test_cascaded_gain_matches_tang_far_field_model():
    """Per-cell Friis links with G_e = 4 pi dx dy / lambda^2, coherently combined over N cells, equal Tang et al.'s
    P_r / P_t = G_t G_r (N dx dy)^2 / (16 pi^2 d1^2 d2^2) (TWC 2021, far field, F = 1)."""
    lam = wavelength_m(F_HZ)
    dx = 2 * lam
    n_cells, d1, d2, g_t, g_r = 128, 3.0, 7.0, 10.0, 2.0
    g_cell = ris_element_gain(2.0)
    beta1 = link_gain(d1, F_HZ, 0.0, g_t, g_cell)
    beta2 = link_gain(d2, F_HZ, 0.0, g_cell, g_r)
    rng = np.random.default_rng(0)
    h1 = np.sqrt(beta1) * np.exp(1j * rng.uniform(0, 2 * np.pi, n_cells))
    g2 = np.sqrt(beta2) * np.exp(1j * rng.uniform(0, 2 * np.pi, n_cells))
    theta = np.exp(-1j * np.angle(h1 * g2))  # co-phasing: the optimal single-user phases
    received = abs(np.sum(g2 * theta * h1)) ** 2
    tang = g_t * g_r * (n_cells * dx * dx) ** 2 / (16 * math.pi**2 * d1**2 * d2**2)
    assert received == pytest.approx(tang, rel=1e-9)


def test_the_shipped_absorption_table_is_iturs_own_numbers_for_the_default_atmosphere():
    from dataclasses import asdict

    from ristool.config.compose import load_config
    from ristool.physics import absorption

    table = json.loads(absorption.TABLE.read_text())
    assert len(table) == len(absorption.DEFAULTS)
    for frequency_hz, atmosphere in absorption.DEFAULTS:
        args = absorption.inputs(frequency_hz, atmosphere)
        assert table[absorption.table_key(*args)] == list(absorption.itur_parts_db_km(*args))
    system = load_config([]).system  # the configs' default atmosphere and carrier are in the table
    default = absorption.inputs(system.frequency_hz, absorption.Atmosphere(**asdict(system.atmosphere)))
    assert absorption.table_key(*default) in table
