# Local worker processes (hydra-joblib-launcher); the default launcher of `ristool sweep`.
# Its settings and their defaults: JoblibLauncherConfig in ristool/config/schema.py.
