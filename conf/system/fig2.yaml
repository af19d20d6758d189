# @package _global_
# The paper's Fig. 2 setting: M = 8, N_i = 128, Pt = 10 W, two hops, f = 0.12 THz, B = 12 GHz. These are the
# schema's defaults (SystemConfig and the top-level keys in ristool/config/schema.py), so nothing is set here.
# K: the paper writes K = 32 but also K <= M; ristool's default reading serves K = M = 8 users at once
# (docs/model.md, decision 1). RIS element gain null: 4 pi dx dy / lambda^2 = 17.0 dBi at 2 lambda spacing.
