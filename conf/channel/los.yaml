# Rician: plane-wave LOS with ULA/UPA array responses plus Rayleigh scatter. k_factor_db: null = pure LOS.
name: los
k_factor_db: 10.0
