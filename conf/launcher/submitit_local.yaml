# The submitit code path of `launcher=slurm`, run as local processes: try a cluster sweep on a laptop first.
# Its settings and their defaults: SubmititLocalLauncherConfig in ristool/config/schema.py.
