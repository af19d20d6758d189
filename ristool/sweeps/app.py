"""The Hydra application a sweep launches: `python -m ristool.sweeps.app --multirun +manifest=PATH +chunk=0,1,...`.

Hydra's launcher (basic, joblib, submitit local or SLURM) runs one task per chunk; the task runs that chunk's jobs
(`runner.run_chunk`). `ristool sweep` writes the manifest and the overrides; nobody calls this by hand.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from ristool.sweeps.runner import run_chunk


@hydra.main(version_base="1.3", config_path=None, config_name=None)
def task(cfg: DictConfig) -> list[str]:
    return run_chunk(str(cfg.manifest), int(cfg.chunk))


if __name__ == "__main__":
    task()
