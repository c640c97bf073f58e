"""zoo's set metrics at the sizes other projects use, beside the reference packages.

Cases, each timed in a fresh Python process (so that each peak memory is its own), the median
of ``--rounds`` calls:

- Coverage + Density (k = 5) of ``N`` generated and ``N`` real 64-d features, ``N`` in
  ``--sizes`` (default 2,000, 10,000 and 50,000): a ``Coverage`` and a ``Density`` metric
  updated and computed as a user would (fresh metrics every round, the shared counts cleared),
  against ``prdc.compute_prdc`` (all four of its numbers) and against prdc's own steps that
  Coverage and Density need (the real k-NN radii, the real-fake distances and the two
  formulas), so that the ratio does not count its precision and recall. ``method="kdtree"``
  (the previous implementation's KD-trees) runs at the sizes up to ``--kdtree-max``.
- MMD² (the median bandwidth) at the same sizes, against the previous implementation (dense
  float64 ``torch.cdist`` kernel matrices and ``scipy.spatial.distance.pdist``'s median) up
  to ``--dense-max``.
- ChamferDistance of two uniform point sets in the unit cube, ``--points`` (default 10k, 100k
  and 1M), against ``point_cloud_utils.chamfer_distance`` (which sums the two directions where
  zoo averages them: its value is halved to compare).

prdc at 50,000 is not run: its three 50,000^2 distance matrices take 30 GB (float32).
The features are float32 N(0, 1) (real) and N(0.05, 1.1^2) (generated), seeded; prdc gets the
same arrays. Each row reports the value beside the reference's, and their difference.

The peak is the child's ``VmHWM`` over its baseline after the imports and the inputs
(``benchmarks/memory.py``'s measure).

Goals (issue 21), on this 2-core machine: Coverage + Density at least 5x faster than prdc at
10,000; MMD² at 10,000 under 2 s; Chamfer no slower than point-cloud-utils; memory under 2 GiB
at 50,000.

Usage: ``pip install -e ".[bench]"`` (prdc, point-cloud-utils), then
``python benchmarks/metrics.py [--sizes 2000,10000,50000] [--points 10000,100000,1000000]
[--rounds 3]``. ``--child CASE SIZE`` runs one case here and prints one JSON line.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from memory import peak_rss_mib  # noqa: E402  (benchmarks/memory.py, beside this file)

DIM = 64
K = 5
SEED = 0


def features(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(real, fake)``: two ``(n, 64)`` float32 feature sets."""
    rng = np.random.default_rng(SEED)
    real = rng.normal(size=(n, DIM)).astype(np.float32)
    fake = (rng.normal(size=(n, DIM)) * 1.1 + 0.05).astype(np.float32)
    return real, fake


def points(n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(SEED)
    return rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-0.5, 0.5, (n, 3))


# -- the cases: each returns a call to time, which returns the values it computed --------------


def case_cd_zoo(n: int, method: str = "auto") -> Callable[[], dict]:
    import torch

    import zoo.metrics.prdc as prdc_module
    from zoo.metrics import Coverage, Density

    real, fake = (torch.from_numpy(a) for a in features(n))

    def run() -> dict:
        prdc_module._last_counts = None  # time the computation, not the shared counts
        coverage, density = Coverage(k=K, method=method), Density(k=K, method=method)
        for metric in (coverage, density):
            metric.update(fake, real)
        return {"coverage": coverage.compute().item(), "density": density.compute().item()}

    return run


def case_cd_kdtree(n: int) -> Callable[[], dict]:
    return case_cd_zoo(n, "kdtree")


def case_cd_prdc(n: int) -> Callable[[], dict]:
    from prdc import compute_prdc

    real, fake = features(n)

    def run() -> dict:
        with contextlib.redirect_stdout(io.StringIO()):  # prdc prints the set sizes
            values = compute_prdc(real, fake, K)
        return {name: float(value) for name, value in values.items()}

    return run


def case_cd_prdc_steps(n: int) -> Callable[[], dict]:
    """prdc's own functions for what Coverage and Density need, and its two formulas."""
    from prdc.prdc import compute_nearest_neighbour_distances, compute_pairwise_distance

    real, fake = features(n)

    def run() -> dict:
        radii = compute_nearest_neighbour_distances(real, K)
        distances = compute_pairwise_distance(real, fake)
        inside = distances < radii[:, None]
        return {
            "coverage": float((distances.min(axis=1) < radii).mean()),
            "density": float(inside.sum(axis=0).mean() / K),
        }

    return run


def case_mmd_zoo(n: int) -> Callable[[], dict]:
    import torch

    from zoo.metrics import MMD2

    real, fake = (torch.from_numpy(a) for a in features(n))

    def run() -> dict:
        metric = MMD2()
        metric.update(fake, real)
        return {"mmd2": metric.compute().item()}

    return run


def case_mmd_dense(n: int) -> Callable[[], dict]:
    """The previous implementation: pdist's median, then three dense float64 kernel matrices."""
    import torch
    from scipy.spatial.distance import pdist

    real, fake = (torch.from_numpy(a).double() for a in features(n))

    def run() -> dict:
        h = float(np.median(pdist(real.numpy())))
        gamma = 1.0 / (2.0 * h * h)

        def kernel(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
            return torch.exp(-gamma * torch.cdist(a, b).square())

        def mean_off_diagonal(k: torch.Tensor) -> torch.Tensor:
            return (k.sum() - k.diagonal().sum()) / (len(k) * (len(k) - 1))

        xx, yy = mean_off_diagonal(kernel(fake, fake)), mean_off_diagonal(kernel(real, real))
        return {"mmd2": float(xx + yy - 2 * kernel(fake, real).mean())}

    return run


def case_chamfer_zoo(n: int) -> Callable[[], dict]:
    import torch

    from zoo.metrics import ChamferDistance

    a, b = (torch.from_numpy(p)[None] for p in points(n))

    def run() -> dict:
        metric = ChamferDistance()
        metric.update(a, b)
        return {"chamfer": float(metric.cd_sum / metric.count)}

    return run


def case_chamfer_pcu(n: int) -> Callable[[], dict]:
    import point_cloud_utils as pcu

    a, b = points(n)

    def run() -> dict:
        return {"chamfer": float(pcu.chamfer_distance(a, b)) / 2}  # pcu sums the directions

    return run


CASES = {name[len("case_") :]: fn for name, fn in globals().items() if name.startswith("case_")}


def run_child(case: str, n: int, rounds: int) -> dict:
    call = CASES[case](n)
    baseline = peak_rss_mib()
    seconds = []
    for _ in range(rounds):
        start = time.perf_counter()
        values = call()
        seconds.append(time.perf_counter() - start)
    return {
        "case": case,
        "n": n,
        "seconds": statistics.median(seconds),
        "peak_mib": peak_rss_mib() - baseline,
        "values": values,
    }


def child(case: str, n: int, rounds: int) -> dict:
    out = subprocess.run(
        [sys.executable, __file__, "--child", case, str(n), "--rounds", str(rounds)],
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode:
        raise SystemExit(f"{case} at {n} failed:\n{out.stderr[-3000:]}")
    row = json.loads(out.stdout.strip().splitlines()[-1])
    print(
        f"  {case:>16} n={n:>9,}: {row['seconds']:8.3f} s, {row['peak_mib']:7.0f} MiB", flush=True
    )
    return row


# -- the tables ---------------------------------------------------------------------------------


def _ratio(baseline: dict | None, row: dict) -> str:
    return f"{baseline['seconds'] / row['seconds']:.1f}x" if baseline else "-"


def _time(row: dict | None) -> str:
    return f"{row['seconds']:.3f} s" if row else "not run"


def _diff(a: dict | None, b: dict | None, key: str) -> str:
    return f"{abs(a['values'][key] - b['values'][key]):.1e}" if a and b else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="2000,10000,50000")
    parser.add_argument("--points", default="10000,100000,1000000")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--prdc-max", type=int, default=10000)
    parser.add_argument("--kdtree-max", type=int, default=10000)
    parser.add_argument("--dense-max", type=int, default=10000)
    parser.add_argument("--child", nargs=2, metavar=("CASE", "SIZE"))
    args = parser.parse_args()
    if args.child:
        print(json.dumps(run_child(args.child[0], int(args.child[1]), args.rounds)))
        return

    sizes = [int(s) for s in args.sizes.split(",")]
    lines = [
        "Coverage + Density (k = 5, 64-d, N generated and N real), median of "
        f"{args.rounds} rounds, each case in its own process:",
        "",
        "| N | zoo | peak | prdc steps C+D need | ratio | prdc (all four) | ratio | "
        "zoo KD-trees | coverage, density: zoo − prdc |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n in sizes:
        zoo = child("cd_zoo", n, args.rounds)
        steps = child("cd_prdc_steps", n, args.rounds) if n <= args.prdc_max else None
        full = child("cd_prdc", n, args.rounds) if n <= args.prdc_max else None
        kdtree = child("cd_kdtree", n, 1) if n <= args.kdtree_max else None
        lines.append(
            f"| {n:,} | {_time(zoo)} | {zoo['peak_mib']:.0f} MiB | {_time(steps)} | "
            f"{_ratio(steps, zoo)} | {_time(full)} | {_ratio(full, zoo)} | {_time(kdtree)} | "
            f"{_diff(zoo, full, 'coverage')}, {_diff(zoo, full, 'density')} |"
        )
    lines += [
        "",
        "MMD² (median bandwidth, 64-d):",
        "",
        "| N | zoo | peak | previous (dense float64) | ratio | zoo − previous |",
        "|---|---|---|---|---|---|",
    ]
    for n in sizes:
        zoo = child("mmd_zoo", n, args.rounds)
        dense = child("mmd_dense", n, 1) if n <= args.dense_max else None
        lines.append(
            f"| {n:,} | {_time(zoo)} | {zoo['peak_mib']:.0f} MiB | {_time(dense)} | "
            f"{_ratio(dense, zoo)} | {_diff(zoo, dense, 'mmd2')} |"
        )
    lines += [
        "",
        "ChamferDistance (3-D, N points each):",
        "",
        "| N | zoo | peak | point-cloud-utils | ratio | zoo − pcu / 2 |",
        "|---|---|---|---|---|---|",
    ]
    for n in [int(s) for s in args.points.split(",")]:
        zoo = child("chamfer_zoo", n, args.rounds)
        pcu = child("chamfer_pcu", n, args.rounds)
        lines.append(
            f"| {n:,} | {_time(zoo)} | {zoo['peak_mib']:.0f} MiB | {_time(pcu)} | "
            f"{_ratio(pcu, zoo)} | {_diff(zoo, pcu, 'chamfer')} |"
        )
    print("\n" + "\n".join(lines))


if __name__ == "__main__":
    main()
