"""Peak resident memory of grid decoding, marching cubes and Chamfer distance at scale.

The issue's bound: decoding a 256^3 occupancy grid with the VAE decoder and evaluating Chamfer
distance on 1 M points each stay under 2 GiB of resident memory. Cases, each in a fresh Python
process so that each peak is its own:

- ``import``: the bare imports every case makes (torch, zoo's models, metrics and meshing);
- ``decode_dense``: ``decode_grid`` of one latent at ``--resolution``^3 with the paper-size
  decoder (``recipes/paper/vae_occupancy.yaml``: latent 32, 4 hidden layers of 256, sinusoidal
  encoding of 6 octaves), random weights;
- ``decode_multires``: ``decode_grid_multires`` of the same latent from a 16^3 base;
- ``marching_cubes``: ``grid_to_mesh`` of the dense decode's grid (read from a ``.npy`` file
  that ``decode_dense`` writes, so the case holds only the grid and the mesh);
- ``chamfer``: ``ChamferDistance`` of two ``--points``-point sets (uniform in the cube).

Random weights decode a near-constant field with no surface, so the decoder's output bias is
shifted by the median logit of a 32^3 decode: about half of the cube is inside and the 0.5
level set is a surface (a random network's: bumpier, with more faces and a wider refinement
band than a trained shape's, so the multires and marching-cubes peaks lean high).

The peak is the child's ``VmHWM`` (``/proc/self/status``): the high-water mark of its own
address space. ``getrusage(RUSAGE_SELF).ru_maxrss`` is not used on Linux because the kernel
folds into it the parent's peak at ``exec`` (a pytest parent with torch would count twice);
elsewhere it is the fallback. The baseline is the ``VmHWM`` right after the imports, before the
case builds its inputs, so ``peak - baseline`` is what the case adds. The wall time is the
case's own call (not the imports, not building the inputs).

Usage: ``OMP_NUM_THREADS=1 python benchmarks/memory.py [--resolution 256] [--points 1000000]
[--cases decode_dense,chamfer] [--limit-mib 2048]``. Exits 1 when a case's peak reaches
``--limit-mib``. ``--child CASE`` runs one case in this process and prints one JSON line (what
the parent and ``tests/core/test_memory.py`` read).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASES = ("import", "decode_dense", "decode_multires", "marching_cubes", "chamfer")
GRID_FILE = "dense_grid.npy"


# -- measuring ------------------------------------------------------------------------------------


def peak_rss_mib() -> float:
    """This process's peak resident set size so far, in MiB (``VmHWM``; see the module doc)."""
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024  # kB
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024  # bytes on macOS, kB else


def import_everything() -> None:
    """The imports that every case makes, so that the baseline is the same in every child."""
    import numpy  # noqa: F401
    import torch  # noqa: F401

    import zoo.geometry.meshing  # noqa: F401
    import zoo.metrics  # noqa: F401
    import zoo.models  # noqa: F401
    import zoo.recipe  # noqa: F401


# -- the cases ------------------------------------------------------------------------------------


def paper_vae():
    """The paper-size occupancy VAE with random weights, its 0.5 level set moved into the cube
    (the decoder's output bias shifted by the median logit of a 32^3 decode)."""
    import torch

    from zoo.models.vae import decode_grid
    from zoo.recipe import load_recipe
    from zoo.registry import VAES

    cfg = load_recipe(REPO / "recipes/paper/vae_occupancy.yaml").cfg["task"]["vae"]
    torch.manual_seed(0)
    vae = VAES.build(cfg, "task.vae").eval().requires_grad_(False)
    z = torch.randn(1, vae.latent_dim)
    vae.decoder[-1].bias -= torch.logit(decode_grid(vae, z, 32)).median()
    return vae, z


def case_import(args: argparse.Namespace, workdir: Path) -> tuple[Callable[[], str], str]:
    return (lambda: ""), "torch, zoo.models, zoo.metrics, zoo.geometry.meshing"


def case_decode_dense(args: argparse.Namespace, workdir: Path) -> tuple[Callable[[], str], str]:
    import numpy as np

    from zoo.models.vae import decode_grid

    vae, z = paper_vae()
    R = args.resolution

    def run() -> str:
        probs = decode_grid(vae, z, R)[0]
        np.save(workdir / GRID_FILE, probs.numpy())  # marching_cubes' input (a view: no copy)
        return f"{float((probs >= 0.5).float().mean()):.0%} of voxels inside"

    return run, f"1 latent, {R}^3 = {R**3 / 1e6:.1f} M points, hidden {vae.decoder[-1].in_features}"


def case_decode_multires(args: argparse.Namespace, workdir: Path) -> tuple[Callable[[], str], str]:
    from zoo.models.multires import MultiresStats, base_resolution_for, decode_grid_multires

    vae, z = paper_vae()
    R = args.resolution
    base = base_resolution_for(R)
    stats = MultiresStats()

    def run() -> str:
        decode_grid_multires(vae, z, R, base, stats=stats)
        return f"{stats.total_points / 1e6:.2f} M points decoded"

    return run, f"1 latent, {R}^3 from {base}^3"


def case_marching_cubes(args: argparse.Namespace, workdir: Path) -> tuple[Callable[[], str], str]:
    import numpy as np

    from zoo.geometry.meshing import grid_to_mesh

    path = workdir / GRID_FILE
    if not path.exists():
        raise SystemExit(f"marching_cubes reads {path}: run the decode_dense case first")
    grid = np.load(path)

    def run() -> str:
        mesh = grid_to_mesh(grid)
        return f"{0 if mesh is None else len(mesh.faces) / 1e6:.2f} M faces"

    return run, f"{grid.shape[0]}^3 grid of decode_dense"


def case_chamfer(args: argparse.Namespace, workdir: Path) -> tuple[Callable[[], str], str]:
    import torch

    from zoo.metrics import ChamferDistance

    n = args.points
    g = torch.Generator().manual_seed(0)
    preds = torch.rand(1, n, 3, generator=g) - 0.5
    target = torch.rand(1, n, 3, generator=g) - 0.5

    def run() -> str:
        metric = ChamferDistance()
        metric.update(preds, target)
        return f"CD {float(metric.compute()):.5f}"

    return run, f"2 x {n / 1e6:g} M points"


SETUPS = {
    "import": case_import,
    "decode_dense": case_decode_dense,
    "decode_multires": case_decode_multires,
    "marching_cubes": case_marching_cubes,
    "chamfer": case_chamfer,
}


def run_child(args: argparse.Namespace) -> dict:
    """Run one case in this process; returns its row (peaks in MiB, wall time in seconds)."""
    import_everything()
    baseline = peak_rss_mib()
    run, what = SETUPS[args.child](args, Path(args.workdir))
    start = time.perf_counter()
    result = run()
    wall = time.perf_counter() - start
    return {
        "case": args.child,
        "what": what,
        "result": result,
        "peak_mib": peak_rss_mib(),
        "baseline_mib": baseline,
        "wall_s": wall,
    }


# -- the parent -----------------------------------------------------------------------------------


def child_row(case: str, args: argparse.Namespace, workdir: Path) -> dict:
    """Run ``case`` in a fresh interpreter and return the row it prints."""
    command = [
        sys.executable,
        str(Path(__file__).resolve()),
        "--child",
        case,
        "--workdir",
        str(workdir),
        "--resolution",
        str(args.resolution),
        "--points",
        str(args.points),
    ]
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=REPO)
    if done.returncode != 0:
        raise RuntimeError(f"case {case} failed (exit {done.returncode}):\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def table(rows: list[dict]) -> str:
    """Markdown table of the rows."""
    lines = [
        "| case | peak RSS (MiB) | baseline RSS (MiB) | added (MiB) | wall (s) | inputs | result |",
        "| --- | ---: | ---: | ---: | ---: | --- | --- |",
    ]
    for r in rows:
        added = r["peak_mib"] - r["baseline_mib"]
        lines.append(
            f"| {r['case']} | {r['peak_mib']:.0f} | {r['baseline_mib']:.0f} | {added:.0f} | "
            f"{r['wall_s']:.1f} | {r['what']} | {r['result']} |"
        )
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--resolution", type=int, default=256, help="voxels per side")
    parser.add_argument("--points", type=int, default=1_000_000, help="points per Chamfer set")
    parser.add_argument("--cases", default=",".join(CASES), help=f"comma-separated: {CASES}")
    parser.add_argument("--limit-mib", type=float, default=2048.0, help="the bound on a peak")
    parser.add_argument("--child", choices=CASES, help=argparse.SUPPRESS)
    parser.add_argument("--workdir", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    unknown = set(args.cases.split(",")) - set(CASES)
    if unknown:
        parser.error(f"unknown cases {sorted(unknown)}; choose from {', '.join(CASES)}")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.child:
        print(json.dumps(run_child(args)))
        return 0
    cases = [c for c in CASES if c in args.cases.split(",")]
    if "marching_cubes" in cases and "decode_dense" not in cases:
        cases.insert(cases.index("marching_cubes"), "decode_dense")  # it writes the grid
    with tempfile.TemporaryDirectory(prefix="zoo-memory-") as tmp:
        rows = []
        for case in cases:
            rows.append(child_row(case, args, Path(tmp)))
            print(f"{case}: {rows[-1]['peak_mib']:.0f} MiB", file=sys.stderr, flush=True)
    print(f"threads: OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', '1')}")
    print(table(rows))
    over = [r["case"] for r in rows if r["peak_mib"] >= args.limit_mib]
    if over:
        print(f"over {args.limit_mib:.0f} MiB: {', '.join(over)}")
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
