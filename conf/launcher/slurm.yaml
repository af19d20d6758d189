# A SLURM cluster through hydra-submitit-launcher. Run `ristool sweep` on the login node: it submits an array,
# waits for it and aggregates the results. E.g. launcher=slurm launcher.partition=gpu launcher.gpus_per_node=1 device=cuda
# The settings and their defaults (SlurmLauncherConfig in ristool/config/schema.py): partition, account, qos,
# timeout_min (per task), gpus_per_node, cpus_per_task, mem_gb, array_parallelism (tasks running at once),
# jobs_per_task (pack small jobs into one task, run one after another), setup (shell lines run before each task,
# e.g. ["module load cuda", "source ~/venv/bin/activate"]).
