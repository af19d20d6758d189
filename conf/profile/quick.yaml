# Small budgets for a first look and for CI.
name: quick
realizations: 32
