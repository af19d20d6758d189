"""The benchmark's pieces produce finite, positive figures in the interface's row format (timings are not
asserted: speed is checked by `make bench`, not by tests)."""

from __future__ import annotations

import math

import pytest
import torch

from ristool.bench import bench_method, bench_sum_rate, best_time
from ristool.errors import RistoolError
from ristool.system_model import resolve_device

SMALL = ["antennas=4", "users=2", "elements=8", "profile.realizations=4", "device=cpu"]


def check_rows(rows):
    for row in rows:
        assert set(row) == {"benchmark", "size", "metric", "value", "unit"}
        assert math.isfinite(row["value"]) and row["value"] > 0


def test_method_and_sum_rate_rows():
    cpu = torch.device("cpu")
    check_rows(bench_method("manifold", "tiny", [*SMALL, "method.max_iterations=3"], cpu, repeats=1))
    check_rows([bench_sum_rate("tiny", SMALL, cpu)])
    assert best_time(lambda: sum(range(1000)), repeats=2) > 0


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_cuda_without_a_gpu_is_a_clear_error():
    with pytest.raises(RistoolError, match="device=cuda: no CUDA device"):
        resolve_device("cuda")
    assert resolve_device("auto").type == "cpu"
