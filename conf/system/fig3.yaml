# @package _global_
# The paper's Fig. 3 setting: M = 8, K = 4, N_i = 64, Pt = 5, 20 or 30 W (default 5), two hops, f = 0.12 THz, B = 12 GHz.
hop: 2
pt: 5.0
antennas: 8
users: 4
elements: 64

system:
  name: fig3
  antennas: ${antennas}
  users: ${users}
  elements: ${elements}
  hop: ${hop}
  pt_w: ${pt}
  frequency_hz: 0.12e12
  bandwidth_hz: 12.0e9
  bs_spacing_wavelengths: 0.5
  ris_spacing_wavelengths: 2.0   # the paper's element spacing
  bs_antenna_gain_dbi: 0.0
  user_antenna_gain_dbi: 0.0
  ris_element_gain_dbi: null     # null: 4 pi dx dy / lambda^2 = 17.0 dBi at 2 lambda spacing
  noise_figure_db: 10.0
  noise_temperature_k: 290.0
  scheduling: round_robin        # users > antennas: round-robin slots of at most M users (decision 1)
  atmosphere:
    temperature_k: 288.15
    pressure_hpa: 1013.25
    water_vapour_g_m3: 7.5
