# Random unit-modulus phases on every RIS of the chain, then ZF (or regularised ZF) on the effective channel.
name: random
precoder: zf
power_allocation: waterfilling
