"""Channel files: `channels.npz` (and MATLAB `.mat` with the same names), as README.md ("Channel files") specifies.

Keys (R realizations, M antennas, K users, I RISs with N_1..N_I elements), complex arrays:
    W [R, K, M]; H1 [R, N_1, M]; Hi [R, N_i, N_(i-1)], i = 2..I; Gi [R, K, N_i] (absent: RIS i reaches no user)
and the scalars pt_w (W), noise_w (W), bandwidth_hz (Hz). Other keys are kept as extras and otherwise ignored.

Reading never unpickles (`allow_pickle=False`) and refuses, with the file and key named: a missing or unreadable
file, a missing key, inconsistent shapes, non-finite values, real arrays where complex ones are expected.
Writing goes to a temporary file in the same folder that is then renamed, so a file is never half-written.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np

from ristool.channels.channel_set import ChannelSet
from ristool.errors import RistoolError
from ristool.io_atomic import Write, atomic_write, npz_writer

SCALARS = ("pt_w", "noise_w", "bandwidth_hz")
_LINK_KEY = re.compile(r"^[HG](\d+)$")


def channels_to_arrays(channel_set: ChannelSet) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {"W": channel_set.W}
    for i, h in enumerate(channel_set.H, start=1):
        arrays[f"H{i}"] = h
    for i, g in enumerate(channel_set.G, start=1):
        if g is not None:
            arrays[f"G{i}"] = g
    arrays.update({"pt_w": np.asarray(channel_set.pt_w), "noise_w": np.asarray(channel_set.noise_w)})
    arrays["bandwidth_hz"] = np.asarray(channel_set.bandwidth_hz)
    for key, value in channel_set.extras.items():
        arrays.setdefault(key, np.asarray(value))
    return arrays


def channels_writer(channel_set: ChannelSet, path: str | Path) -> Write:
    """The bytes of a channel file for `path`'s suffix: .npz, or .mat through scipy.io.savemat."""
    arrays = channels_to_arrays(channel_set)
    suffix = Path(path).suffix
    if suffix == ".mat":
        from scipy.io import savemat

        return lambda f: savemat(f, arrays, do_compression=False, oned_as="column")
    if suffix == ".npz":
        return npz_writer(arrays)
    raise RistoolError(f"channel file {path}: expected a .npz or .mat name")


def save_channels(channel_set: ChannelSet, path: str | Path) -> Path:
    """Write `channel_set` to `path` (.npz or .mat), atomically."""
    return atomic_write(path, channels_writer(channel_set, path))


ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")  # a zip's first local header, or an empty zip: what np.load reads as npz


def _is_zip(path: Path) -> bool:
    """Whether the file at `path` begins as a zip archive does (an .npz is one; a truncated one still does, and is
    then named unreadable); True where it cannot be opened, so that the reader names the reason."""
    try:
        with path.open("rb") as f:
            return f.read(4) in ZIP_MAGIC
    except OSError:
        return True


def _read_arrays(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise RistoolError(f"channel file {path}: no such file")
    if path.suffix == ".npz" and not _is_zip(path):  # np.load would try it as a pickle, and say so
        raise RistoolError(f"channel file {path}: not an npz archive (a zip of .npy arrays, as numpy.savez writes it)")
    try:
        if path.suffix == ".mat":
            from scipy.io import loadmat

            data = loadmat(str(path), squeeze_me=False, mat_dtype=False)
            return {k: np.asarray(v) for k, v in data.items() if not k.startswith("__")}
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError, NotImplementedError) as error:
        reason = " ".join(str(error).split()) or type(error).__name__
        if "pickle" in reason.lower() or "object arrays" in reason.lower():
            reason = "it holds pickled objects, which are never loaded"
        raise RistoolError(f"channel file {path}: unreadable ({reason})") from None
    except Exception as error:  # scipy raises assorted types on corrupt .mat files
        raise RistoolError(f"channel file {path}: unreadable ({type(error).__name__})") from None
    raise RistoolError(f"channel file {path}: expected a .npz or .mat file")


def _complex(path: Path, key: str, value: np.ndarray, ndim: int) -> np.ndarray:
    if value.dtype == object:
        raise RistoolError(f"channel file {path}: key {key} holds objects; expected a complex array")
    if not np.iscomplexobj(value):
        raise RistoolError(f"channel file {path}: key {key} is {value.dtype}; expected a complex array")
    if value.ndim != ndim:
        raise RistoolError(f"channel file {path}: key {key} has shape {value.shape}; expected {ndim} dimensions")
    if not np.isfinite(value).all():
        raise RistoolError(f"channel file {path}: key {key} holds non-finite values (NaN or Inf)")
    if value.dtype not in (np.complex64, np.complex128):
        value = value.astype(np.complex128)
    return value


def _scalar(path: Path, key: str, value: np.ndarray | None) -> float:
    if value is None:
        raise RistoolError(f"channel file {path}: missing key {key} (a positive scalar)")
    if value.size != 1 or not np.issubdtype(value.dtype, np.number) or np.iscomplexobj(value):
        raise RistoolError(f"channel file {path}: key {key} must be one real number, got shape {value.shape}")
    number = float(value.reshape(()))
    if not np.isfinite(number) or number <= 0:
        raise RistoolError(f"channel file {path}: key {key} must be positive and finite, got {number}")
    return number


def load_channels(path: str | Path) -> ChannelSet:
    """Read and check a channel file; returns a `ChannelSet` with the file's P_t, noise and bandwidth."""
    path = Path(path)
    arrays = _read_arrays(path)
    if "W" not in arrays:
        raise RistoolError(f"channel file {path}: missing key W (the direct channels, [R, K, M] complex)")
    W = _complex(path, "W", arrays["W"], 3)
    R, K, M = W.shape
    indices = sorted(int(m.group(1)) for k in arrays if (m := _LINK_KEY.match(k)) and k.startswith("H"))
    hop = len(indices)
    if indices != list(range(1, hop + 1)):
        raise RistoolError(f"channel file {path}: keys H1..HI must be consecutive, found H{indices}")
    H: list[np.ndarray] = []
    previous = M
    for i in range(1, hop + 1):
        h = _complex(path, f"H{i}", arrays[f"H{i}"], 3)
        expected_cols = previous
        if h.shape[0] != R or h.shape[2] != expected_cols:
            want = f"({R}, N_{i}, {expected_cols})"
            raise RistoolError(f"channel file {path}: key H{i} has shape {h.shape}; expected {want}")
        H.append(h)
        previous = h.shape[1]
    G: list[np.ndarray | None] = []
    for i in range(1, hop + 1):
        g = arrays.get(f"G{i}")
        if g is None:
            G.append(None)
            continue
        g = _complex(path, f"G{i}", g, 3)
        if g.shape != (R, K, H[i - 1].shape[1]):
            expected = (R, K, H[i - 1].shape[1])
            raise RistoolError(f"channel file {path}: key G{i} has shape {g.shape}; expected {expected}")
        G.append(g)
    extra_g = sorted(k for k in arrays if (m := _LINK_KEY.match(k)) and k.startswith("G") and int(m.group(1)) > hop)
    if extra_g:
        raise RistoolError(f"channel file {path}: key {extra_g[0]} has no matching H (the file has {hop} RISs)")
    pt_w, noise_w, bandwidth_hz = (_scalar(path, key, arrays.get(key)) for key in SCALARS)
    known = {"W", *SCALARS, *(f"H{i}" for i in range(1, hop + 1)), *(f"G{i}" for i in range(1, hop + 1))}
    extras = {k: v for k, v in arrays.items() if k not in known}
    return ChannelSet(W=W, H=H, G=G, pt_w=pt_w, noise_w=noise_w, bandwidth_hz=bandwidth_hz, extras=extras)
