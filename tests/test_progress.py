"""Long work shows progress on a terminal (stderr, tqdm with disable=None: quiet where stderr is not a terminal, as
in these tests), here forced on into a buffer: a sweep's jobs, a training run's stages and steps, make reproduce's
stages."""

from __future__ import annotations

import io
import re
from pathlib import Path

from tqdm import tqdm

from ristool import api

TINY = ["antennas=4", "users=2", "elements=8", "hop=1"]


def forced(monkeypatch, module: str) -> tuple[io.StringIO, list[tqdm]]:
    """Replace `module`'s tqdm by one that draws into a buffer; returns the buffer and the bars made."""
    shown, bars = io.StringIO(), []

    class Forced(tqdm):
        def __init__(self, *args, **kwargs):
            assert kwargs.get("disable", "unset") is None or kwargs.get("disable") is True, kwargs  # quiet off a tty
            self.drawn = kwargs.get("disable") is None  # what a terminal would show
            if self.drawn:
                kwargs.update(disable=False, file=shown, mininterval=0)
            super().__init__(*args, **kwargs)
            bars.append(self)

    monkeypatch.setattr(f"{module}.tqdm", Forced)
    return shown, bars


def test_a_training_run_says_what_it_waits_for_then_counts_its_steps(tmp_path, monkeypatch):
    shown, bars = forced(monkeypatch, "ristool.jobs.train")
    steps = ["profile.episodes=2", "profile.steps_per_episode=3", "profile.checkpoint_every=3"]
    api.train(*TINY, "method=es", *steps, "method.reference=null", output_dir=str(tmp_path / "run"))
    text = shown.getvalue()
    assert "train: its channels and learner" in text and "train: episode 1 of 2" in text
    assert "train: episode 2 of 2" in text and "6/6" in text
    assert [(bar.n, bar.total) for bar in bars] == [(6, 6)]


def test_a_sweeps_bar_counts_its_jobs_and_the_parts_a_grown_job_adds(tmp_path, monkeypatch):
    shown, bars = forced(monkeypatch, "ristool.sweeps.driver")
    common = [*TINY, "method=zf", "distance=2,4", "launcher=basic", f"output_dir={tmp_path}"]
    api.sweep(*common, "profile.realizations=2")
    api.sweep(*common, "profile.realizations=3")
    api.sweep(*common, "profile.realizations=3")  # nothing to run: no bar drawn
    assert [(bar.n, bar.total, bar.drawn) for bar in bars] == [(2, 2, True), (2, 2, True), (2, 2, False)]
    assert "sweep: 100%" in shown.getvalue() and "2/2" in shown.getvalue()


def test_make_reproduce_counts_the_stages_it_announces():
    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    recipe = makefile.split("\nreproduce:", 1)[1].split("\n\n", 1)[0]
    stages = re.findall(r"\bstage (\w+)", recipe)
    declared = re.search(r"^REPRODUCE_STAGES := (\d+)", makefile, re.M)
    assert declared is not None and int(declared.group(1)) == len(stages) == len(set(stages))
