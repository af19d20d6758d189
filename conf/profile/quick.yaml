# Small budgets for a first look and for CI: the schema's defaults (ProfileConfig), 32 realizations and, for
# DDPG, Z = 4 episodes of T = 500 steps (the paper's 5000 x 20000 is the paper profile).
