# Local worker processes (hydra-joblib-launcher); the default launcher of `ristool sweep`.
# launcher.n_jobs: jobs at once (null, the default: this machine's cores). JoblibLauncherConfig in
# ristool/config/schema.py.
