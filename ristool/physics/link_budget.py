"""Large-scale power gains of the links and the receiver noise.

Every link of the chain, BS -> RIS, RIS -> RIS, RIS -> user and BS -> user, is modelled as a Friis link between
two radiating elements, one element of each end:

    beta(d) = G_tx G_rx (c / (4 pi f d))^2 exp(-k(f) d) 10^(-L_clutter(d) / 10)

with G the gain of one element (a BS antenna, a user antenna, or one RIS unit cell) and k(f) the molecular
absorption coefficient (ITU-R P.676). A RIS unit cell of size dx x dy has the gain G_e = 4 pi dx dy / lambda^2.
With this choice the coherent sum over the N cells of one RIS gives, for optimal phases,

    P_r = P_t G_t G_r (N dx dy)^2 / (16 pi^2 d_1^2 d_2^2)

which is the far-field path-loss model of Tang et al., "Wireless Communications With Reconfigurable Intelligent
Surface: Path Loss Modeling and Experimental Measurement", IEEE TWC 2021 (eq. for the far-field beamforming case,
with the normalised radiation pattern F = 1 at boresight and unit reflection amplitude). Chains of RISs multiply
one such factor per hop, so the cascaded gain is physically consistent and no extra "RIS path-loss" constant is
needed. tests/test_physics.py checks both identities.
"""

from __future__ import annotations

import math

import numpy as np

from ristool.physics.constants import BOLTZMANN_J_K, SPEED_OF_LIGHT_M_S


def db_to_linear(value_db: float) -> float:
    return float(10.0 ** (value_db / 10.0))


def wavelength_m(frequency_hz: float) -> float:
    """lambda = c / f; 2.498 mm at 0.12 THz."""
    return SPEED_OF_LIGHT_M_S / frequency_hz


CLARKE_COHERENCE = 0.423
"""T_c f_D: the rule of thumb sqrt(9 / (16 pi)) = 0.423, the geometric mean of Clarke's model's time over which
the envelope's correlation stays above 1/2 (9 / (16 pi f_D) = 0.179 / f_D) and 1 / f_D (Rappaport, Wireless
Communications, 2nd ed., ch. 5). The 1/2-correlation time is 0.42 times as long: 0.45 ms at 1 m/s and 0.15 ms
at 3 m/s at 0.12 THz."""


def coherence_time_s(frequency_hz: float, speed_m_s: float) -> float:
    """T_c = 0.423 / f_D (CLARKE_COHERENCE) with the Doppler spread f_D = v / lambda: how long a channel stays
    about the same for a user moving at `speed_m_s`; 1.06 ms at 1 m/s and 0.35 ms at 3 m/s at 0.12 THz
    (f_D = 400 and 1,200 Hz)."""
    return CLARKE_COHERENCE * wavelength_m(frequency_hz) / speed_m_s


def spreading_gain(distance_m: np.ndarray | float, frequency_hz: float) -> np.ndarray:
    """Free-space spreading gain (c / (4 pi f d))^2 between isotropic elements: 1 / 74.03 dB at 1 m, 120 GHz."""
    d = np.asarray(distance_m, dtype=float)
    return (SPEED_OF_LIGHT_M_S / (4.0 * math.pi * frequency_hz * d)) ** 2


def ris_element_gain(spacing_wavelengths: float) -> float:
    """Gain 4 pi dx dy / lambda^2 of one RIS unit cell of side `spacing_wavelengths` * lambda (square cells).

    The paper's spacing of 2 lambda gives 16 pi, 17.0 dBi.
    """
    return 4.0 * math.pi * spacing_wavelengths**2


def link_gain(
    distance_m: np.ndarray | float,
    frequency_hz: float,
    absorption_per_m: float,
    gain_tx: float,
    gain_rx: float,
    clutter_db_per_m: float = 0.0,
    extra_loss_db: float = 0.0,
) -> np.ndarray:
    """Large-scale power gain beta of one link (linear), element to element; same shape as `distance_m`.

    beta = G_tx G_rx (c / (4 pi f d))^2 exp(-k d) 10^(-(clutter_db_per_m d + extra_loss_db) / 10)
    """
    d = np.asarray(distance_m, dtype=float)
    loss_db = clutter_db_per_m * d + extra_loss_db
    return (
        gain_tx * gain_rx * spreading_gain(d, frequency_hz) * np.exp(-absorption_per_m * d) * 10.0 ** (-loss_db / 10.0)
    )


def thermal_noise_w(bandwidth_hz: float, noise_figure_db: float, temperature_k: float = 290.0) -> float:
    """sigma^2 = k T B F: -73.2 dBm over 12 GHz at 290 K before the noise figure F."""
    return BOLTZMANN_J_K * temperature_k * bandwidth_hz * 10.0 ** (noise_figure_db / 10.0)
