# Local worker processes (hydra-joblib-launcher); the default launcher of `ristool sweep`.
name: joblib
n_jobs: null      # jobs at once; null: this machine's cores
