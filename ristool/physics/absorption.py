"""Molecular (gaseous) absorption from ITU-R P.676 (Annex 1, line by line), through the `itur` package.

The specific attenuation gamma(f, atmosphere) in dB/km is computed once per frequency and atmosphere and cached;
the absorption of a link of length d is then exp(-k d) with k = gamma * ln(10) / 10 / 1000 in 1/m, so arrays of
distances never reach `itur` (which is slow per call and re-runs its line sum for every array element).

Importing `itur` costs about 1.7 s (its package loads every model, astropy's units and scipy.stats with them),
which every process that draws a channel would pay: a sweep's workers, every `ristool` command. So the values
of the atmospheres ristool uses by default come from `absorption_table.json` beside this module, `itur`'s own
numbers for exactly those inputs, written by `python -m ristool.physics.absorption` (DEFAULTS) and checked
against `itur` by tests/test_physics.py; any other input goes to `itur`.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path


@dataclass(frozen=True)
class Atmosphere:
    """The gas the link crosses.

    temperature_k: absolute temperature T (K).
    pressure_hpa: total barometric pressure (hPa); P.676 takes the dry-air part p = P - e.
    water_vapour_g_m3: water-vapour density rho (g/m^3); its partial pressure is e = rho T / 216.7 (hPa).
    The values ristool uses by default are `system.atmosphere` (AtmosphereConfig in ristool/config/schema.py).
    """

    temperature_k: float
    pressure_hpa: float
    water_vapour_g_m3: float

    @property
    def vapour_pressure_hpa(self) -> float:
        """e = rho T / 216.7 (ITU-R P.453)."""
        return self.water_vapour_g_m3 * self.temperature_k / 216.7

    @property
    def dry_pressure_hpa(self) -> float:
        return self.pressure_hpa - self.vapour_pressure_hpa


TABLE = Path(__file__).with_name("absorption_table.json")
DEFAULTS = [(f_hz, Atmosphere(288.15, 1013.25, 7.5)) for f_hz in (0.12e12, 0.3e12)]
"""The (frequency, atmosphere) pairs of the table: the configs' default (AtmosphereConfig) at 0.12 THz and at
300 GHz."""


def table_key(frequency_ghz: float, dry_pressure_hpa: float, water_vapour_g_m3: float, temperature_k: float) -> str:
    """The exact inputs of one P.676 evaluation, as the table's key (every float in its shortest exact repr)."""
    return ",".join(repr(float(x)) for x in (frequency_ghz, dry_pressure_hpa, water_vapour_g_m3, temperature_k))


@lru_cache(maxsize=1)
def _table() -> dict[str, list[float]]:
    return json.loads(TABLE.read_text()) if TABLE.is_file() else {}


@lru_cache(maxsize=256)
def _specific_attenuation_parts_db_km(
    frequency_ghz: float, dry_pressure_hpa: float, water_vapour_g_m3: float, temperature_k: float
) -> tuple[float, float]:
    kept = _table().get(table_key(frequency_ghz, dry_pressure_hpa, water_vapour_g_m3, temperature_k))
    if kept is not None:
        return float(kept[0]), float(kept[1])
    return itur_parts_db_km(frequency_ghz, dry_pressure_hpa, water_vapour_g_m3, temperature_k)


def itur_parts_db_km(
    frequency_ghz: float, dry_pressure_hpa: float, water_vapour_g_m3: float, temperature_k: float
) -> tuple[float, float]:
    """(gamma_oxygen, gamma_water) in dB/km from `itur` itself."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import itur.models.itu676 as p676

        oxygen = p676.gamma0_exact(frequency_ghz, dry_pressure_hpa, water_vapour_g_m3, temperature_k)
        water = p676.gammaw_exact(frequency_ghz, dry_pressure_hpa, water_vapour_g_m3, temperature_k)
    return float(oxygen.value), float(water.value)


def specific_attenuation_db_km(frequency_hz: float, atmosphere: Atmosphere) -> tuple[float, float]:
    """(gamma_oxygen, gamma_water) in dB/km at `frequency_hz`, ITU-R P.676 Annex 1.

    At 120 GHz, 288.15 K, 7.5 g/m^3, 1013.25 hPa: 0.880 + 0.625 = 1.505 dB/km.
    """
    if not 1e9 <= frequency_hz <= 1e12:
        from ristool.errors import RistoolError

        raise RistoolError(f"system.frequency_hz: ITU-R P.676 covers 1 GHz to 1 THz, got {frequency_hz:g} Hz")
    return _specific_attenuation_parts_db_km(*inputs(frequency_hz, atmosphere))


def absorption_coefficient_per_m(frequency_hz: float, atmosphere: Atmosphere) -> float:
    """k(f) in 1/m such that the absorption gain of a link of length d is exp(-k d)."""
    gamma_db_km = sum(specific_attenuation_db_km(frequency_hz, atmosphere))
    return gamma_db_km * math.log(10.0) / 10.0 / 1000.0


def inputs(frequency_hz: float, atmosphere: Atmosphere) -> tuple[float, float, float, float]:
    """The arguments of one P.676 evaluation (GHz, dry hPa, g/m^3, K), as `specific_attenuation_db_km` passes them."""
    return frequency_hz / 1e9, atmosphere.dry_pressure_hpa, atmosphere.water_vapour_g_m3, atmosphere.temperature_k


def write_table(path: Path = TABLE) -> None:
    """`itur`'s values at DEFAULTS, written to `path` (atomically)."""
    from ristool.io_atomic import atomic_write_text

    table = {table_key(*inputs(f, a)): list(itur_parts_db_km(*inputs(f, a))) for f, a in DEFAULTS}
    atomic_write_text(path, json.dumps(table, indent=1) + "\n")


if __name__ == "__main__":
    write_table()
    print(f"written {TABLE}")
