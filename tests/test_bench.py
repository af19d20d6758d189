"""The benchmark's pieces produce finite, positive figures in the interface's row format (timings are not
asserted: speed is checked by `make bench`, not by tests)."""

from __future__ import annotations

import math

import pytest
import torch

from ristool.bench import bench_method, best_time
from ristool.errors import RistoolError
from ristool.system_model import resolve_device

SMALL = ["antennas=4", "users=2", "elements=8", "profile.realizations=4", "device=cpu"]


def check_rows(rows):
    for row in rows:
        assert set(row) == {"benchmark", "size", "metric", "value", "unit"}
        assert math.isfinite(row["value"]) and row["value"] > 0


def test_method_rows():
    cpu = torch.device("cpu")
    check_rows(bench_method("manifold", "tiny", [*SMALL, "method.max_iterations=3"], cpu, repeats=1))
    assert best_time(lambda: sum(range(1000)), repeats=2) > 0


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_cuda_without_a_gpu_is_a_clear_error():
    with pytest.raises(RistoolError, match="device=cuda: no CUDA device"):
        resolve_device("cuda")
    assert resolve_device("auto").type == "cpu"


def test_sum_rate_grid_rows_and_the_scaling_figure(tmp_path):
    import pandas as pd

    from ristool.bench import bench_sum_rate_grid, cascade_size, reproduce_rows, scaling_figure

    assert cascade_size([64, 64], 8) == 64 * 8 + 64 * 64
    rows = bench_sum_rate_grid(1, 16, 4, 8, torch.device("cpu")) + bench_sum_rate_grid(2, 32, 4, 8, torch.device("cpu"))
    check_rows(rows)
    table = pd.DataFrame(rows)
    assert set(table["metric"]) == {"realizations_per_s", "cascade_size", "ns_per_cascade_element", "gflops"}
    scaling_figure(table, tmp_path / "scaling.png")
    assert (tmp_path / "scaling.png").stat().st_size > 5000
    (tmp_path / "times.csv").write_text("stage,wall_s\nfig2_zf,12\nplots,5\n")
    stages = {r["metric"]: r["value"] for r in reproduce_rows(tmp_path / "times.csv")}
    assert stages == {"fig2_zf_wall_s": 12.0, "plots_wall_s": 5.0, "total_wall_s": 17.0}
    assert reproduce_rows(tmp_path / "absent.csv") == []
