"""Memory at scale: a 256^3 dense decode and a 1 M-point Chamfer distance stay under 2 GiB.

Each case runs in a fresh interpreter through ``benchmarks/memory.py --child`` (the paper-size
decoder of ``recipes/paper/vae_occupancy.yaml`` with random weights; two uniform 1 M-point
sets), which reports its own peak resident set size (``VmHWM``: the child's address space
only, not this pytest process's). Only the memory is asserted, never the time.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LIMIT_MIB = 2048.0


def _benchmark():
    spec = importlib.util.spec_from_file_location("memory_benchmark", REPO / "benchmarks/memory.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.parametrize(
    ("case", "what"),
    [("decode_dense", "decode_grid at 256^3"), ("chamfer", "ChamferDistance of 2 x 1 M points")],
)
def test_peak_resident_memory_stays_under_2_gib(case: str, what: str, tmp_path: Path):
    bench = _benchmark()
    args = bench.parse_args(["--resolution", "256", "--points", "1000000"])
    row = bench.child_row(case, args, tmp_path)
    assert row["peak_mib"] < LIMIT_MIB, (
        f"{what} peaked at {row['peak_mib']:.0f} MiB of resident memory (the bare imports "
        f"{row['baseline_mib']:.0f} MiB), over {LIMIT_MIB:.0f} MiB: the work is not chunked "
        "(see `python benchmarks/memory.py`)"
    )
    assert row["baseline_mib"] < row["peak_mib"]  # the child measured itself, not nothing
