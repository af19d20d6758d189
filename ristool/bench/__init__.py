"""ristool's measurements: how fast the batched paths are, and how good the learners and classical methods are,
one module per family (quality shares speed's), each run one way:

    python -m ristool.bench FAMILY [options]        (`python -m ristool.bench --help` lists them)

    speed       `make bench`: sum-rate evaluation, the methods, the DDPG step, memory (BENCHMARKS.md)
    quality     `make bench-quality`: the learners' time to 0.90 and 0.95 of manifold at the long budgets
    ddpg        the DDPG ablation, its stages declared once (docs/ablation.md)
    learners    the learners at equal reward evaluations (docs/ablation.md, BENCHMARKS.md)
    sb3         Stable-Baselines3's TD3 on the gymnasium environment, beside ristool's agents
    diagnose    why Table I's agent stalls (docs/ablation.md "Diagnosis")
    ao-quality  AO against an independent reference, and its cost (BENCHMARKS.md)
    latency     a decision's time against its quality, every method; the unfolded policy's generalisation
    scaling     time and memory against the surface size N (BENCHMARKS.md, docs/model.md)
    motion      how short a decision's latency must be for a moving user (docs/model.md, "Users who move")
    memory      `make memory`: the peak resident memory of train and evaluate at both paper settings (README.md)

Each family declares its cases, writes its tables through `ristool.tables` (CSV and markdown side by side) under
its `--out`, and fills the documents' generated blocks from them (`--assemble`); nothing is written elsewhere but
the copies a command is asked for. A family's figures are drawn by `ristool.figures`, bench.csv's contract is
`ristool.benchmarks`, its times are taken by `ristool.timing` and the decision timer (`evaluation.timer`), and
`bench.timing` holds what the families share. Every learner runs through the shared episode loop (`rl.loop`), as
`ristool train` and `ristool evaluate` run it.
"""
