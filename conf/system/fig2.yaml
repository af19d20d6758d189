# @package _global_
# The paper's Fig. 2 setting. Its values are the schema's defaults (SystemConfig and the top-level keys in
# ristool/config/schema.py), so only the option's name is set here. K: the paper writes K = 32 but also K <= M;
# ristool's default reading serves K = M users at once (docs/model.md, decision 1).

system:
  name: fig2
