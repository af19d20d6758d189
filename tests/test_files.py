"""Channel files: round trips through .npz and .mat, and every malformed file refused with its name."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from ristool.channels.draw import draw_channels
from ristool.channels.files import load_channels, save_channels
from ristool.errors import RistoolError
from ristool.io_atomic import atomic_write, atomic_write_text, text_writer
from ristool.jobs.run_folder import write_run_folder


@pytest.fixture
def channel_set(small_cfg):
    return draw_channels(small_cfg)


@pytest.mark.parametrize("suffix", [".npz", ".mat"])
def test_round_trip(tmp_path, channel_set, suffix):
    path = save_channels(channel_set, tmp_path / f"channels{suffix}")
    back = load_channels(path)
    np.testing.assert_array_equal(back.W, channel_set.W)
    for a, b in zip(back.H, channel_set.H, strict=True):
        np.testing.assert_array_equal(a, b)
    assert back.G[0] is None
    np.testing.assert_array_equal(back.G[1], channel_set.G[1])
    assert (back.pt_w, back.noise_w, back.bandwidth_hz) == (channel_set.pt_w, channel_set.noise_w, 12e9)
    assert back.elements == [16, 16] and back.hop == 2
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def valid_arrays(rng, R=2, K=2, M=3, N=(4, 5)):
    def cn(*shape):
        return rng.standard_normal(shape) + 1j * rng.standard_normal(shape)

    arrays = {"W": cn(R, K, M), "H1": cn(R, N[0], M), "H2": cn(R, N[1], N[0]), "G2": cn(R, K, N[1])}
    arrays.update(pt_w=np.float64(1.0), noise_w=np.float64(1e-3), bandwidth_hz=np.float64(1e9))
    return arrays


def write(tmp_path, arrays, name="c.npz"):
    path = tmp_path / name
    np.savez(path, **arrays)
    return path


def test_a_file_from_another_program_loads(tmp_path):
    path = write(tmp_path, valid_arrays(np.random.default_rng(0)) | {"comment": np.array("from numpy")})
    ch = load_channels(path)
    assert ch.hop == 2 and ch.G[0] is None and ch.users == 2 and "comment" in ch.extras


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda a: a.pop("W"), "missing key W"),
        (lambda a: a.pop("noise_w"), "missing key noise_w"),
        (lambda a: a.update(H2=a["H2"][:, :, :3]), "key H2 has shape"),
        (lambda a: a.update(G2=a["G2"][:, :1]), "key G2 has shape"),
        (lambda a: a.update(H1=a["H1"][:1]), "key H1 has shape"),
        (lambda a: a.update(W=a["W"].real), "key W is float64; expected a complex array"),
        (lambda a: a.update(W=a["W"] * np.nan), "key W holds non-finite"),
        (lambda a: a.update(H2=np.where(a["H2"] == a["H2"][0, 0, 0], np.inf, a["H2"])), "key H2 holds non-finite"),
        (lambda a: a.update(pt_w=np.float64(-1)), "key pt_w must be positive"),
        (lambda a: a.update(bandwidth_hz=np.ones(3)), "key bandwidth_hz must be one real number"),
        (lambda a: a.update(G3=a["G2"]), "key G3 has no matching H"),
        (lambda a: a.update(H4=a["H2"]), "must be consecutive"),
        (lambda a: a.update(W=a["W"][0]), "expected 3 dimensions"),
    ],
)
def test_malformed_files_are_refused_with_file_and_key(tmp_path, mutate, message):
    arrays = valid_arrays(np.random.default_rng(1))
    mutate(arrays)
    path = write(tmp_path, arrays)
    with pytest.raises(RistoolError, match=message) as info:
        load_channels(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_pickled_objects_are_never_loaded(tmp_path):
    arrays = valid_arrays(np.random.default_rng(2))
    arrays["W"] = np.array([{"evil": 1}], dtype=object)
    path = tmp_path / "pickled.npz"
    np.savez(path, **arrays, allow_pickle=True)
    with pytest.raises(RistoolError, match="pickled objects"):
        load_channels(path)


def test_missing_truncated_and_garbage_files(tmp_path, channel_set):
    with pytest.raises(RistoolError, match="no such file"):
        load_channels(tmp_path / "absent.npz")
    good = save_channels(channel_set, tmp_path / "good.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(RistoolError, match="unreadable"):
        load_channels(truncated)
    garbage = tmp_path / "garbage.mat"
    garbage.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(RistoolError, match="unreadable"):
        load_channels(garbage)
    other = tmp_path / "channels.txt"
    other.write_text("W = 1")
    with pytest.raises(RistoolError, match=".npz or .mat"):
        load_channels(other)


def test_an_atomic_write_that_fails_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = atomic_write_text(tmp_path / "table.csv", "old\n")

    def broken(handle):
        handle.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        atomic_write(target, broken)
    assert target.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_written_files_and_run_folders_have_the_modes_of_a_plain_write(tmp_path):
    """mkstemp and mkdtemp create 0600 files and 0700 folders: results must stay readable as the umask allows."""
    old = os.umask(0o027)
    try:
        path = atomic_write_text(tmp_path / "a.txt", "x")
        run = write_run_folder(tmp_path / "run", {"metrics.csv": text_writer("a\n1\n")}, "seed: 0\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert stat.S_IMODE(run.stat().st_mode) == 0o750
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in run.iterdir()} == {
        "config.yaml": 0o640,
        "metrics.csv": 0o640,
    }
