# The submitit code path of `launcher=slurm`, run as local processes: try a cluster sweep on a laptop first.
name: submitit_local
n_jobs: null      # tasks at once, the jobs shared among them; null: this machine's cores
timeout_min: 60
