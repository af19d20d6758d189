# The submitit code path of `launcher=slurm`, run as local processes: try a cluster sweep on a laptop first.
# launcher.n_jobs: tasks at once, the jobs shared among them (null: this machine's cores); launcher.timeout_min.
