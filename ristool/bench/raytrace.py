"""`python -m ristool.bench raytrace`: what one traced realization costs (docs/model.md, "Ray-traced scenes").

Fig. 3's two-hop chain (M = 8, N = 64, K = 4) in Sionna RT's street canyon at 10 m, up to two reflections, one
thread (Dr.Jit's and numpy's), no cache: per `arrays` form, the first draw of this process (the scene's loading and
the trace kernels' compilation, or their reading from Dr.Jit's disk cache, with it) and then `DRAWS` draws of one
realization each, other seeds (median and worst). Writes results/bench/raytrace/tracing.csv and .md, and
materials.csv/.md: every ITU-R P.2040 material at the carrier as `channels.raytraced.carrier_material` gives it
(the law's range, extrapolated or not); `--assemble DOCUMENT` fills its blocks `raytrace/tracing` and
`raytrace/materials`.
"""

from __future__ import annotations

import importlib
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ristool.tables import Rows, fill_blocks, write_table

FAMILY, PART, MATERIALS = "raytrace", "tracing", "materials"
SETTING = [
    "system=fig3",
    "hop=2",
    "distance=10",
    "channel=raytraced",
    "channel.cache_dir=null",
    "profile.realizations=1",
]
ARRAYS = {"plane": 5, "image": 5, "elements": 1}  # each form and its draws after the first (elements: one, 40 s)


def materials(frequency_hz: float) -> pd.DataFrame:
    """Every P.2040 material of Sionna RT's table at `frequency_hz`: its permittivity and conductivity there, the
    frequency range of the law they come from, and whether that is an extrapolation."""
    from ristool.channels.raytraced import carrier_material, sionna_rt

    table = sionna_rt().radio_materials.itu.ITU_MATERIALS_PROPERTIES
    rows = []
    for name in table:
        eps_r, sigma, (low, high) = carrier_material(name, frequency_hz)
        inside = low <= frequency_hz / 1e9 <= high
        rows.append(
            {
                "material": name,
                "relative permittivity": f"{eps_r:.3g}",
                "conductivity (S/m)": f"{sigma:.3g}",
                "law's range (GHz)": f"{low:g}-{high:g}",
                "at the carrier": "within its range" if inside else "extrapolated",
            }
        )
    return pd.DataFrame(rows)


def run(out: Path) -> pd.DataFrame:
    """The tables (module docstring): materials.csv/.md, then tracing.csv/.md row by row."""
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(name, "1")
    from ristool.channels.draw import draw_channels
    from ristool.config.compose import load_config

    importlib.import_module("drjit").set_thread_count(1)  # by name: Dr.Jit's stubs do not parse under mypy
    write_table(materials(load_config(SETTING).system.frequency_hz), out, MATERIALS)
    rows = Rows(out, PART, show=True)
    for arrays, draws in ARRAYS.items():
        times = []
        for seed in range(draws + 1):
            cfg = load_config([*SETTING, f"channel.arrays={arrays}", f"seed={seed}"])
            start = time.perf_counter()
            draw_channels(cfg)
            times.append(time.perf_counter() - start)
        after = np.array(times[1:])
        rows.append(
            {
                "arrays": arrays,
                "first draw (s)": f"{times[0]:.2f}",
                "later draws": len(after),
                "median (s)": f"{np.median(after):.2f}",
                "worst (s)": f"{after.max():.2f}",
            }
        )
    return pd.DataFrame(list(rows))


def assemble(out: Path, documents: list[Path]) -> list[str]:
    """Fill the blocks raytrace/tracing and raytrace/materials of `documents` from `out`."""
    return fill_blocks(documents, FAMILY, out, (PART, MATERIALS))
