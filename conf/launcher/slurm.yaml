# A SLURM cluster through hydra-submitit-launcher. Run `ristool sweep` on the login node: it submits an array,
# waits for it and aggregates the results. E.g. launcher=slurm launcher.partition=gpu launcher.gpus_per_node=1 device=cuda
# Its settings and their defaults: SlurmLauncherConfig in ristool/config/schema.py (setup: shell lines run before
# each task, e.g. ["module load cuda", "source ~/venv/bin/activate"]).
