# Random unit-modulus phases on every RIS of the chain, then ZF (or regularised ZF) on the effective channel.
# The keys and their defaults: RandomConfig in ristool/config/schema.py.
defaults:
  - base_random
  - _self_
