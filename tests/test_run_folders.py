"""Nothing written is replaced without being asked, and a run that cannot end well is refused before its work:
an output_dir holding another run, a folder that cannot be written, a resume of another run, a sequence too large
to write."""

from __future__ import annotations

import shutil

import pytest
from typer.testing import CliRunner

from ristool.cli import app

runner = CliRunner()
TINY = ["antennas=4", "users=2", "elements=8", "hop=1", "profile.realizations=2"]
TRAIN = [*TINY, "profile.episodes=1", "profile.steps_per_episode=4", "profile.checkpoint_every=4"]


def _one_line(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    assert len(result.output.strip().splitlines()) == 1 and "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in result.output, result.output


@pytest.mark.parametrize(("job", "written"), [("evaluate", "metrics.csv"), ("generate", "channels.npz")])
def test_a_run_folder_is_replaced_only_when_asked(tmp_path, job, written):
    out = tmp_path / "run"
    assert runner.invoke(app, [job, *TINY, f"output_dir={out}"]).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    again = runner.invoke(app, [job, *TINY, "seed=3", f"output_dir={out}"])
    _one_line(again, str(out), written, "overwrite=true")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing touched
    replaced = runner.invoke(app, [job, *TINY, "seed=3", "overwrite=true", f"output_dir={out}"])
    assert replaced.exit_code == 0, replaced.output
    assert (out / written).read_bytes() != before[written]
    assert "seed: 3" in (out / "config.yaml").read_text()


def test_a_folder_of_ones_own_files_is_written_into(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("kept")
    assert runner.invoke(app, ["evaluate", *TINY, f"output_dir={out}"]).exit_code == 0
    assert (out / "metrics.csv").is_file() and (out / "notes.txt").read_text() == "kept"


def test_no_job_writes_over_another_jobs_run(tmp_path):
    out = tmp_path / "trained"
    assert runner.invoke(app, ["train", *TRAIN, "method.reference=null", f"output_dir={out}"]).exit_code == 0
    _one_line(runner.invoke(app, ["evaluate", *TINY, f"output_dir={out}"]), "already holds a training run")
    _one_line(runner.invoke(app, ["generate", *TINY, f"output_dir={out}"]), "already holds a training run")
    evaluated = tmp_path / "evaluated"
    assert runner.invoke(app, ["evaluate", *TINY, f"output_dir={evaluated}"]).exit_code == 0
    _one_line(runner.invoke(app, ["train", *TRAIN, f"output_dir={evaluated}"]), "already holds an evaluation")
    # resume=true restarts afresh only where a run was killed before its first checkpoint, not in an evaluation
    _one_line(runner.invoke(app, ["train", *TRAIN, "resume=true", f"output_dir={evaluated}"]), "an evaluation")


@pytest.mark.parametrize("where", ["/proc/ristool", "a_file", "a_file/below"])
def test_an_output_dir_that_cannot_be_written_is_refused_before_the_work(tmp_path, monkeypatch, where):
    (tmp_path / "a_file").write_text("x")
    out = where if where.startswith("/") else str(tmp_path / where)
    monkeypatch.setattr("ristool.jobs.evaluate.channel_chunks", _no_work)
    _one_line(runner.invoke(app, ["evaluate", *TINY, f"output_dir={out}"]), "output_dir")


def _no_work(*args, **kwargs):
    raise AssertionError("the work began before the refusal")


def test_a_resume_of_another_run_is_refused_before_the_training_pool_is_drawn(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert runner.invoke(app, ["train", *TRAIN, "method.reference=null", f"output_dir={out}"]).exit_code == 0
    monkeypatch.setattr("ristool.jobs.train.training_data", _no_work)
    other = runner.invoke(app, ["train", *TRAIN, "pt=20", "resume=true", f"output_dir={out}"])
    _one_line(other, "made for system.pt_w=10.0", "not 20.0")
    (out / "checkpoint.pt").write_bytes(b"garbage")  # and a checkpoint that cannot be read: refused as early
    resumed = runner.invoke(app, ["train", *TRAIN, "method.reference=null", "resume=true", f"output_dir={out}"])
    _one_line(resumed, "not a ristool checkpoint")


def test_a_sequence_too_large_to_write_is_refused_before_any_draw(tmp_path, monkeypatch):
    monkeypatch.setattr("ristool.jobs.generate.draw_sequence", _no_work)
    monkeypatch.setattr("ristool.jobs.generate.draw_channels", _no_work)
    huge = ["speed_m_s=1", "motion.duration_ms=1e6", "profile.realizations=100000", f"output_dir={tmp_path / 'g'}"]
    _one_line(runner.invoke(app, ["generate", *huge]), "motion.duration_ms=1e+06", "GiB")
    assert not (tmp_path / "g").exists()
    # the size counts the users' links of every RIS that serves a user, as drawn
    one = runner.invoke(app, ["generate", *TINY, "speed_m_s=1", "motion.duration_ms=1", "output_dir=" + str(tmp_path)])
    assert "work began" in str(one.exception)  # it fits, so the draw is reached


@pytest.mark.parametrize("where", ["/proc/ristool_cache", "a_file"])
def test_a_traced_draw_whose_cache_cannot_be_written_is_refused_before_the_trace(tmp_path, monkeypatch, where):
    pytest.importorskip("sionna.rt")
    (tmp_path / "a_file").write_text("x")
    cache = where if where.startswith("/") else str(tmp_path / where)
    monkeypatch.setattr("ristool.channels.raytraced.traced_scene", _no_work)
    result = runner.invoke(
        app, ["evaluate", *TINY, "channel=raytraced", f"channel.cache_dir={cache}", f"output_dir={tmp_path / 'e'}"]
    )
    _one_line(result, "channel.cache_dir")
    assert not (tmp_path / "e").exists()


def test_a_sweeps_interrupted_job_is_redone_in_its_own_folder(tmp_path):
    from ristool.sweeps.driver import sweep

    out = tmp_path / "sweep"
    common = [*TINY, "method=zf", "distance=2,4", "launcher=basic", f"output_dir={out}"]
    assert sweep(common).done == 2
    folder = sorted(out.glob("jobs/*/result.json"))[0].parent
    (folder / "result.json").unlink()  # killed after its files, before its record
    shutil.copy(folder / "metrics.csv", tmp_path / "before.csv")
    again = sweep(common)
    assert (again.done, again.skipped, again.failures) == (1, 1, [])
    assert (folder / "metrics.csv").read_bytes() == (tmp_path / "before.csv").read_bytes()
