# A SLURM cluster through hydra-submitit-launcher. Run `ristool sweep` on the login node: it submits an array,
# waits for it and aggregates the results. E.g. launcher=slurm launcher.partition=gpu launcher.gpus_per_node=1 device=cuda
name: slurm
partition: null
account: null
qos: null
timeout_min: 60          # per task
gpus_per_node: 0
cpus_per_task: 2
mem_gb: 8
array_parallelism: 256   # tasks running at once
jobs_per_task: 1         # pack small jobs into one task, run one after another
setup: []                # shell lines run before each task, e.g. ["module load cuda", "source ~/venv/bin/activate"]
