# Hydra's basic launcher: the sweep's jobs one after another.
