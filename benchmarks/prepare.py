"""Dataset preparation throughput (shapes/s) with 1 and with 2 worker processes, same shapes.

What runs: ``zoo.systems.shape_from_grasp.grasp_data.write_dataset`` on the main job's procedural
specs (three training families, the ``composite`` family held out, one shape in 20) at the
datamodule's default settings (512 + 512 query points, a 32^3 grid, 2048 surface samples, 4 grasps
per shape), once per worker count, each into a fresh folder, in the order given by ``--workers`` and
alternating order over ``--rounds``. The time is the whole call: the spawned pool's start (each
worker imports `zoo.systems.shape_from_grasp.grasp_data`: numpy, trimesh, open3d; not torch), every
shape, the ``.npz`` writes, their sha256 and the rename. Below ``POOL_MIN_JOBS`` shapes (64)
``write_dataset`` does not start a pool at all, so ``--shapes`` must be at least that.

Checked: every split's arrays are identical between the worker counts (each shape draws its
random numbers from its own seed). Also reported: the cost of ``load_prepared`` (the sha256 of
every file, then the arrays) on the result, the check that ``GraspDataModule.setup`` pays, and
the seconds a spawned pool takes to start (included in its run's time).

"cores used" is CPU seconds (this process and the pool's workers) over wall seconds: below the
worker count, the machine did not give the workers their cores (other jobs held them), and the
ratio then measures the machine, not the pool. ``os.getloadavg()`` is printed before and after.

With ``--touch-data`` the run compares data settings instead of worker counts, at the first
worker count: the defaults against the main job's touch settings (``free_points=64``, free
space swept by every grasp's fingers, and ``eval_grasps_per_shape=8``), side by side, and
counts the val and held-out shapes that got all 8 grasps; the first 4 grasps of each shape
must be the same in both (the extra work draws no random numbers before them).

Usage: ``python benchmarks/prepare.py [--shapes 256] [--workers 1,2] [--rounds 1] [--seed 0]
[--touch-data]``.
About 75 ms per shape on one idle core, so the defaults take about a minute on two cores.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from zoo.data.cache import POOL_MIN_JOBS, CacheFolder
from zoo.data.shape_specs import ShapeSpec, procedural_specs
from zoo.geometry.shapes import FAMILIES
from zoo.systems.shape_from_grasp.grasp_data import (
    FORMAT_VERSION,
    PreparedSplit,
    load_prepared,
    write_dataset,
)


def main_job_specs(n_shapes: int, seed: int) -> dict[str, list[ShapeSpec]]:
    """The main job's splits at ``n_shapes`` training-family shapes (+ 1 in 20 held out)."""
    return procedural_specs(n_shapes, FAMILIES, "composite", max(1, n_shapes // 20), 0.1, seed)


def cpu_seconds() -> float:
    """CPU time of this process and of its reaped children (the pool's workers), user + sys."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def data_settings(touch: bool):
    """The datamodule's default preparation settings, or (``touch``) the main job's."""
    from zoo.systems.shape_from_grasp.datamodule import (
        GraspDataModule,  # here: spawned workers re-import this script
    )

    extra = {"free_points": 64, "eval_grasps_per_shape": 8} if touch else {}
    return GraspDataModule(**extra).settings


def prepare_once(
    root: Path, specs: dict[str, list[ShapeSpec]], workers: int, tag: str, touch: bool = False
) -> tuple[float, float, Path]:
    """Prepare ``specs`` into a fresh folder under ``root`` (``touch``: with the touch
    settings); returns (wall seconds, CPU seconds of this process and the workers, folder)."""
    settings = data_settings(touch)
    target = root / f"{tag}-w{workers}"
    start, cpu = time.perf_counter(), cpu_seconds()
    with CacheFolder(target, FORMAT_VERSION).writing() as writer:
        meta = {"settings": vars(settings)}
        write_dataset(writer, specs, settings, False, meta, False, workers=workers)
    return time.perf_counter() - start, cpu_seconds() - cpu, target


def pool_start_seconds(workers: int) -> float:
    """Seconds for a spawned pool of ``workers`` to start and import what preparing needs."""
    start = time.perf_counter()
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=context) as pool:
        list(pool.map(_import_grasp_data, range(workers)))
    return time.perf_counter() - start


def _import_grasp_data(_: int) -> int:
    import zoo.systems.shape_from_grasp.grasp_data  # noqa: F401  (open3d, trimesh, torch with it)

    return os.getpid()


def differing_arrays(a: dict[str, PreparedSplit], b: dict[str, PreparedSplit]) -> list[str]:
    """``split/key`` of every array that differs between two prepared datasets."""
    if set(a) != set(b):
        return [f"splits {sorted(a)} vs {sorted(b)}"]
    return [
        f"{split}/{key}"
        for split in a
        for key in a[split].arrays.keys() | b[split].arrays.keys()
        if not np.array_equal(a[split].arrays.get(key), b[split].arrays.get(key))
    ]


def timed_load(folder: Path) -> tuple[float, dict[str, PreparedSplit]]:
    start = time.perf_counter()
    splits, _ = load_prepared(folder)
    return time.perf_counter() - start, splits


def folder_megabytes(folder: Path) -> float:
    return sum(p.stat().st_size for p in folder.glob("*.npz")) / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", type=int, default=256, help="training-family shapes")
    parser.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    parser.add_argument("--rounds", type=int, default=1, help="runs per worker count")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--touch-data", action="store_true", help="compare the touch settings with the defaults"
    )
    args = parser.parse_args()
    workers = [int(w) for w in args.workers.split(",")]
    if args.shapes < POOL_MIN_JOBS:
        parser.error(f"--shapes must be at least {POOL_MIN_JOBS}: fewer never start a pool")
    specs = main_job_specs(args.shapes, args.seed)
    total = sum(len(s) for s in specs.values())
    print(
        f"{total} shapes ({args.shapes} + {len(specs['heldout'])} held out), cores {os.cpu_count()}"
    )
    print(f"load average before: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    if args.touch_data:
        compare_touch_data(specs, workers[0], args.rounds, args.seed, total)
        return

    seconds: dict[int, list[float]] = {w: [] for w in workers}
    cpu: dict[int, list[float]] = {w: [] for w in workers}
    with tempfile.TemporaryDirectory(prefix="zoo-prepare-bench-") as tmp:
        root = Path(tmp)
        prepare_once(root, main_job_specs(2, args.seed + 1), 1, "warmup")  # imports, first calls
        folders: dict[int, Path] = {}
        for r in range(args.rounds):
            for w in workers if r % 2 == 0 else workers[::-1]:
                elapsed, used, folders[w] = prepare_once(root, specs, w, f"r{r}")
                seconds[w].append(elapsed)
                cpu[w].append(used)
                print(f"round {r}: {w} worker(s) {elapsed:.1f} s, CPU {used:.1f} s")
        loads = {w: timed_load(folders[w]) for w in workers}
        base = loads[workers[0]][1]
        for w in workers[1:]:
            diff = differing_arrays(base, loads[w][1])
            assert not diff, f"{workers[0]} vs {w} workers: arrays differ: {', '.join(diff)}"
        size = folder_megabytes(folders[workers[0]])
        starts = {w: pool_start_seconds(w) for w in workers if w > 1}
    print(f"load average after: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")

    print()
    print("| workers | seconds (median) | shapes/s | ratio to 1st | CPU s | cores used |")
    print("|---|---|---|---|---|---|")
    first = statistics.median(seconds[workers[0]])
    for w in workers:
        median, used = statistics.median(seconds[w]), statistics.median(cpu[w])
        print(
            f"| {w} | {median:.1f} | {total / median:.2f} | {first / median:.2f}x "
            f"| {used:.1f} | {used / median:.2f} |"
        )
    for w, start in starts.items():
        print(f"a spawned pool of {w} starts and imports zoo in {start:.1f} s (within its time)")
    print()
    print(f"arrays identical across workers {args.workers}: yes")
    load_s = loads[workers[0]][0]
    print(f"load_prepared (sha256 check + arrays) of {size:.1f} MiB: {load_s * 1000:.0f} ms")


def compare_touch_data(
    specs: dict[str, list[ShapeSpec]], workers: int, rounds: int, seed: int, total: int
) -> None:
    """The default settings against the touch settings, side by side (module docstring)."""
    seconds: dict[bool, list[float]] = {False: [], True: []}
    with tempfile.TemporaryDirectory(prefix="zoo-prepare-bench-") as tmp:
        root = Path(tmp)
        prepare_once(root, main_job_specs(2, seed + 1), 1, "warmup")
        folders: dict[bool, Path] = {}
        for r in range(rounds):
            for touch in (False, True) if r % 2 == 0 else (True, False):
                tag = f"r{r}-{'touch' if touch else 'default'}"
                elapsed, _, folders[touch] = prepare_once(root, specs, workers, tag, touch)
                seconds[touch].append(elapsed)
                print(f"round {r}: {'touch' if touch else 'default'} settings {elapsed:.1f} s")
        plain, touch = load_prepared(folders[False])[0], load_prepared(folders[True])[0]
        size = {t: folder_megabytes(folders[t]) for t in (False, True)}
    for split in plain:
        g = plain[split].arrays["grasp_mask"].shape[1]
        for key in ("contacts", "contact_mask", "hand_config"):
            assert np.array_equal(plain[split].arrays[key], touch[split].arrays[key][:, :g]), (
                f"{split}/{key}: the first {g} grasps differ"
            )
    old, new = statistics.median(seconds[False]), statistics.median(seconds[True])
    print()
    print("| settings | seconds (median) | shapes/s | MiB |")
    print("|---|---|---|---|")
    print(f"| defaults | {old:.1f} | {total / old:.2f} | {size[False]:.1f} |")
    print(f"| free_points=64, eval_grasps_per_shape=8 | {new:.1f} | {total / new:.2f} | "
          f"{size[True]:.1f} |")  # fmt: skip
    print(f"ratio touch / defaults: {new / old:.2f}x")
    for split in ("val", "heldout"):
        counts = touch[split].arrays["grasp_mask"].sum(axis=1)
        print(f"{split}: {int((counts == 8).sum())} of {len(counts)} shapes have all 8 grasps "
              f"(fewest {int(counts.min())})")  # fmt: skip
    print("the first grasps of every shape are the same with and without the touch settings")


if __name__ == "__main__":
    main()
