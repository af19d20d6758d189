# The reward-only population learner: antithetic evolution strategies on the RIS angles with Adam, F from each
# action's effective channel (ristool/rl/es_search.py; docs/model.md, "Learning from rewards alone").
# The keys and their defaults: EsConfig in ristool/config/schema.py.
defaults:
  - base_es
  - _self_
