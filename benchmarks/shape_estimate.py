"""One grasp -> mesh at 64^3: the dense decode against the multiresolution decode, side by side.

Models (the paper's sizes):

- the VAE of ``recipes/paper/vae_occupancy.yaml`` (latent 32, 4 hidden layers of 256, sinusoidal
  encoding of 6 octaves), the decoder's first layer computing the latent's part once per shape;
- the flow stage of ``recipes/cond_fm_contacts_warm.yaml`` with that VAE: ResMLP 512 x 4,
  conditioner ``vae_contacts`` (512 encoded points), warm-init source, 10 Euler steps.

The decoded field. An untrained decoder gives a near-constant field with no surface, on which
a multiresolution decode looks far better than it is. With ``--ckpt`` the benchmark uses a
trained flow checkpoint (``zoo fit recipes/cond_fm_contacts_warm.yaml``) and grasps of its own
val split. Without one (the default), the paper-size decoder is fitted for ``--fit-steps`` Adam
steps (4096 points a step, bf16 autocast where the CPU has bf16: seconds on an idle CPU) to the occupancy of one
procedural shape per ``--families`` entry (``zoo.geometry.make_shape``, labels from
``OccupancyOracle``, the paper's uniform + near-surface query points), with the latent's weights
(``decoder_latent``) held at zero. Why at zero: every latent, the untrained flow model's
estimate included, then decodes to the fitted shape, while every decode still computes the
latent's part (a zero matrix costs the same), so the end-to-end run decodes a real surface at a
real model's cost; the contacts come from the dataset's grasp simulator on that shape. The
fitted field is an under-trained network's (ripples and small blobs near the surface as well as
the shape), a harder case for a multiresolution decode than a well-trained one; the last table
gives its IoU against the true shape.

Timed side by side in one process, in alternating order each round, medians over ``--rounds``:

1. dense: ``decode_grid`` at 64^3 + ``grid_to_mesh`` (marching cubes);
2. multires: ``decode_grid_multires`` at 64^3 from a 16^3 base + ``grid_to_mesh``;
3. end to end for one grasp: ``task.generate`` (condition encoding + 10 warm-init Euler steps)
   + contact-consistent refinement (``--refine-steps`` Adam steps on the latent against the
   grasp's contacts and its 64 free-space points, ``zoo.systems.shape_from_grasp.refine``; 0: off)
   + multires decode + marching cubes.

Reported: the speed ratio dense / multires (decode alone and decode + mesh), the IoU of the two
thresholded grids (what ``grid_to_mesh`` meshes) and of the two meshes' voxelisations (their
insides at the 64^3 voxel centres, by ray casting), the decoder points each evaluates, the
end-to-end latency and its parts, design variants (upsampling, dilation, base resolution), and
the bound behind a missed goal: to give the dense mesh exactly, a refinement must decode both
ends of every marching-cubes edge that crosses the surface (the dense grid's 6-neighbour band,
about 2 voxels per surface voxel), so ``R^3 / (base^3 + band)`` caps the ratio at equal cost
per point, and the estimate and marching cubes add to the latency whatever the decode costs.
bf16 autocast (the CPU's AMX) is timed beside fp32, with its grid's IoU against the fp32 dense
grid, which must stay >= 0.99 for it to count.

Threads: the multires decode runs many short parallel regions (a few passes a level, each a
handful of small operations), which stall whenever another job holds one of the cores that
torch's threads were promised; on a shared machine ``--threads 1`` gives steadier numbers for
both decodes (the table of threads shows both counts on the first shape).

Usage: ``python benchmarks/shape_estimate.py [--rounds 5] [--fit-steps 300] [--refine-steps 20]
[--families revolution,box,superquadric,composite] [--ckpt PATH] [--threads N] [--bf16 | --no-bf16] [--allocator kept|default]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch

from zoo.allocator import keep_freed_memory
from zoo.geometry.meshing import grid_to_mesh
from zoo.geometry.occupancy import OccupancyOracle, grid_points, sample_query_points
from zoo.geometry.shapes import make_shape
from zoo.models.multires import MultiresStats, decode_grid_multires, surface_band
from zoo.models.vae import OccupancyVAE, decode_grid
from zoo.recipe import load_recipe
from zoo.registry import TASKS
from zoo.systems.shape_from_grasp.sample import grasp_batch

GOALS = {"ratio": 10.0, "iou": 0.99, "latency_ms": 150.0}
TORCH_THREADS = torch.get_num_threads()  # torch's default, before --threads


# -- models -------------------------------------------------------------------------------------


def build_task():
    """The warm-init flow task at recipe size with the paper-size VAE (from its recipe)."""
    paper = load_recipe("recipes/paper/vae_occupancy.yaml").cfg["task"]["vae"]
    overrides = [f"requires.vae.task.vae.{k}={paper[k]}" for k in ("hidden", "layers")]
    recipe = load_recipe("recipes/cond_fm_contacts_warm.yaml", overrides)
    vae_cfg = recipe.cfg["task"]["vae"]
    assert {k: vae_cfg[k] for k in paper} == paper, (vae_cfg, paper)
    torch.manual_seed(0)
    return TASKS.build(recipe.cfg["task"], "task").eval()


def fit_decoder(vae: OccupancyVAE, oracle: OccupancyOracle, mesh, steps: int, seed: int) -> float:
    """Fit the decoder to one shape's occupancy (every latent input's weights at zero: the first
    layer's and, with ``latent_every_layer``, every later layer's); returns the seconds."""
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    pts, occ = sample_query_points(oracle, mesh, rng, n_uniform=100_000, n_surface=100_000)
    pts, occ = torch.from_numpy(pts), torch.from_numpy(occ).float()
    torch.manual_seed(seed)
    vae.decoder_points.reset_parameters()
    for m in vae.decoder.modules():
        if isinstance(m, torch.nn.Linear):
            m.reset_parameters()
    torch.nn.init.zeros_(vae.decoder_latent.weight)
    if vae.decoder_latent_layers is not None:  # latent_every_layer: each layer's latent input too
        torch.nn.init.zeros_(vae.decoder_latent_layers.weight)
    params = [*vae.decoder_points.parameters(), *vae.decoder.parameters()]
    for p in params:
        p.requires_grad_(True)
    opt = torch.optim.Adam(params, lr=1e-3)
    z = torch.zeros(1, vae.latent_dim)
    vae.train()
    for _ in range(steps):
        i = torch.randint(len(pts), (4096,))
        # bf16 where the CPU has it (fitting only: a few times faster); emulated, 3x slower
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16_is_native()):
            logits = vae.decode(pts[i][None], z)[0]
        loss = torch.nn.functional.binary_cross_entropy_with_logits(logits.float(), occ[i])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    vae.eval().requires_grad_(False)
    return time.perf_counter() - start


def simulated_grasp(mesh, oracle: OccupancyOracle, seed: int) -> dict[str, np.ndarray]:
    """One grasp of the shape (the dataset's simulator); surface points if none is found."""
    from zoo.geometry.occupancy import sample_surface
    from zoo.systems.shape_from_grasp.grasp_simulation import simulate_grasps

    rng = np.random.default_rng(seed)
    grasps = simulate_grasps(mesh, oracle, rng, 1, n_free=64)
    if grasps:
        g = grasps[0]
        return {"contacts": g.contacts, "normals": g.normals, "free_points": g.free_points}
    contacts, normals = sample_surface(mesh, rng, 12)
    return {"contacts": contacts, "normals": normals}


# -- measures -----------------------------------------------------------------------------------


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def voxelise(mesh, resolution: int) -> np.ndarray:
    """Inside of a mesh at the voxel centres (ray casting); all empty for no mesh."""
    if mesh is None:
        return np.zeros((resolution,) * 3, dtype=bool)
    inside = OccupancyOracle(mesh).contains(grid_points(resolution))
    return inside.reshape((resolution,) * 3)


def timed(fn: Callable[[], object]) -> tuple[object, float]:
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def ms(values: list[float]) -> float:
    """Median in milliseconds."""
    return 1000 * statistics.median(values)


def best(values: list[float]) -> float:
    """Fastest in milliseconds (the least disturbed by other jobs on a shared machine)."""
    return 1000 * min(values)


def both(values: list[float], digits: int = 0) -> str:
    return f"{ms(values):.{digits}f} ({best(values):.{digits}f})"


def ratio(slow: list[float], fast: list[float]) -> str:
    return f"{ms(slow) / ms(fast):.1f}x ({best(slow) / best(fast):.1f}x)"


class Case:
    """One decoded shape: its latent, its decoder and the true grid (if known)."""

    def __init__(self, name: str, vae: OccupancyVAE, z: torch.Tensor, truth: np.ndarray | None):
        self.name, self.vae, self.z, self.truth = name, vae, z, truth


def bench_case(case: Case, args, bf16: bool) -> dict:
    R, base = args.resolution, args.base
    vae, z = case.vae, case.z
    precisions = ["fp32", "bf16"] if bf16 else ["fp32"]
    times: dict[str, list[float]] = {}
    grids: dict[str, np.ndarray] = {}
    meshes: dict[str, object] = {}
    stats: dict[str, MultiresStats] = {}

    def run(name: str) -> None:
        precision, method = name.split("/")
        ctx = (
            torch.autocast("cpu", dtype=torch.bfloat16)
            if precision == "bf16"
            else torch.autocast("cpu", enabled=False)
        )
        with ctx:
            if method == "dense":
                probs, t_dec = timed(lambda: decode_grid(vae, z, R)[0])
            else:
                s = MultiresStats()
                probs, t_dec = timed(lambda: decode_grid_multires(vae, z, R, base, stats=s)[0])
                stats[name] = s
        grid = probs.float().numpy()
        mesh, t_mesh = timed(lambda: grid_to_mesh(grid))
        times.setdefault(name + "/decode", []).append(t_dec)
        times.setdefault(name + "/mesh", []).append(t_mesh)
        times.setdefault(name + "/total", []).append(t_dec + t_mesh)
        grids[name], meshes[name] = grid >= 0.5, mesh

    names = [f"{p}/{m}" for p in precisions for m in ("dense", "multires")]
    for name in names:  # warm-up round, untimed
        run(name)
    for k in times:
        times[k].clear()
    for r in range(args.rounds):
        for name in names if r % 2 == 0 else names[::-1]:
            run(name)
    ref = grids["fp32/dense"]
    out = {"times": times, "stats": stats, "grids": grids}
    out["grid_iou"] = {n: iou(ref, g) for n, g in grids.items()}
    out["grid_diff"] = {n: int((ref != g).sum()) for n, g in grids.items()}
    ref_vox = voxelise(meshes["fp32/dense"], R)
    out["mesh_iou"] = {n: iou(ref_vox, voxelise(m, R)) for n, m in meshes.items()}
    out["truth_iou"] = iou(case.truth, ref) if case.truth is not None else float("nan")
    # the fewest voxels any refinement must decode for the dense mesh exactly: both ends of
    # every marching-cubes edge that crosses the level set (the dense grid's 6-neighbour band)
    out["exact_band"] = int(surface_band(torch.from_numpy(ref)[None]).sum())
    return out


def bench_variants(case: Case, args) -> list[tuple[str, int, float, float]]:
    """Points, grid IoU against dense and median decode ms of design variants (fp32)."""
    ref = decode_grid(case.vae, case.z, args.resolution)[0] >= 0.5
    rows = []
    variants = [
        ("trilinear, dilation 0, base 16", {"base_resolution": 16}),
        ("nearest, dilation 0, base 16", {"base_resolution": 16, "upsample": "nearest"}),
        ("trilinear, dilation 1, base 16", {"base_resolution": 16, "dilation": 1}),
        (
            "nearest, dilation 1, base 16",
            {"base_resolution": 16, "upsample": "nearest", "dilation": 1},
        ),
        ("trilinear, dilation 0, base 8", {"base_resolution": 8}),
        ("trilinear, dilation 0, base 32", {"base_resolution": 32}),
    ]
    for label, kwargs in variants:
        t = []
        for _ in range(max(3, args.rounds // 2)):
            s = MultiresStats()
            probs, dt = timed(
                lambda s=s, kw=kwargs: decode_grid_multires(
                    case.vae, case.z, args.resolution, stats=s, **kw
                )
            )
            t.append(dt)
        grid = probs[0] >= 0.5
        rows.append((label, s.total_points, iou(ref.numpy(), grid.numpy()), ms(t)))
    return rows


def bench_threads(case: Case, args) -> list[tuple[int, float, float]]:
    """Dense and multires decode ms (fp32, medians, alternating) at the thread count in use,
    torch's default and one thread."""
    default = torch.get_num_threads()
    rows = []
    for threads in dict.fromkeys((default, TORCH_THREADS, 1)):
        torch.set_num_threads(threads)
        t = {"dense": [], "multires": []}
        for r in range(max(3, args.rounds // 2)):
            for name in ("dense", "multires") if r % 2 == 0 else ("multires", "dense"):
                if name == "dense":
                    _, dt = timed(lambda: decode_grid(case.vae, case.z, args.resolution))
                else:
                    _, dt = timed(
                        lambda: decode_grid_multires(case.vae, case.z, args.resolution, args.base)
                    )
                t[name].append(dt)
        rows.append((threads, ms(t["dense"]), ms(t["multires"])))
    torch.set_num_threads(default)
    return rows


def bench_end_to_end(task, vae: OccupancyVAE, grasp, args, bf16: bool) -> dict[str, dict]:
    """estimate (encoding + 10 Euler steps) + refinement + multires decode + marching cubes,
    one grasp; fp32 and (``bf16``) the decode under bf16 autocast, in alternating order each
    round."""
    batch = grasp_batch(grasp, 1)
    task.refine_steps = args.refine_steps
    precisions = ["fp32", "bf16"] if bf16 else ["fp32"]
    out = {
        p: {"estimate": [], "refine": [], "decode": [], "mesh": [], "total": [], "points": []}
        for p in precisions
    }

    def run(precision: str, keep: bool) -> None:
        start = time.perf_counter()
        z = task.generate(batch, args.steps)  # fp32: autocast only slows the small flow model
        t0 = time.perf_counter()
        if args.refine_steps > 0:
            z = task.refine(z, batch)  # fp32: a few small backward passes
        t1 = time.perf_counter()
        s = MultiresStats()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16"):
            probs = decode_grid_multires(vae, z, args.resolution, args.base, stats=s)
        t2 = time.perf_counter()
        grid_to_mesh(probs[0].float().numpy())
        t3 = time.perf_counter()
        if keep:
            times = out[precision]
            for k, v in zip(
                ("estimate", "refine", "decode", "mesh", "total"),
                (t0 - start, t1 - t0, t2 - t1, t3 - t2, t3 - start),
                strict=True,
            ):
                times[k].append(v)
            times["points"].append(s.total_points)

    for p in precisions:  # warm-up
        run(p, keep=False)
    for r in range(args.rounds):
        for p in precisions if r % 2 == 0 else precisions[::-1]:
            run(p, keep=True)
    return out


# -- main ---------------------------------------------------------------------------------------


def case_rows(case: Case, res: dict, args, use_bf16: bool) -> None:
    """Print one shape's rows of the decode table (as soon as it is measured)."""
    R = args.resolution
    precisions = ("fp32", "bf16") if use_bf16 else ("fp32",)
    t = res["times"]
    for p in precisions:
        dn, mr = f"{p}/dense", f"{p}/multires"
        s = res["stats"][mr]
        levels = " + ".join(f"{n} ({k})" for n, k in zip(s.points, s.passes, strict=True))
        print(
            f"| {case.name} | {p} | {both(t[dn + '/decode'])} | {both(t[mr + '/decode'], 1)} | "
            f"{ratio(t[dn + '/decode'], t[mr + '/decode'])} | "
            f"{both(t[dn + '/total'])} | {both(t[mr + '/total'], 1)} | "
            f"{ratio(t[dn + '/total'], t[mr + '/total'])} | "
            f"{res['grid_iou'][mr]:.4f} | {res['grid_diff'][mr]} | {res['mesh_iou'][mr]:.4f} | "
            f"{s.total_points} ({s.total_points / R**3:.1%}) | {levels} |"
        )
    if use_bf16:
        t = res["times"]
        print(
            f"| {case.name} | bf16 multires vs fp32 dense | {both(t['fp32/dense/decode'])} | "
            f"{both(t['bf16/multires/decode'], 1)} | "
            f"{ratio(t['fp32/dense/decode'], t['bf16/multires/decode'])} | | | | "
            f"(bf16 dense: {res['grid_iou']['bf16/dense']:.4f}) | "
            f"({res['grid_diff']['bf16/dense']}) | ({res['mesh_iou']['bf16/dense']:.4f}) | | |"
        )


def bf16_is_native() -> bool:
    """Whether this CPU has bf16 instructions (torch's AVX-512 kernels and up)."""
    return torch.backends.cpu.get_cpu_capability() not in ("DEFAULT", "AVX2", "NO AVX")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--base", type=int, default=16, help="multires base resolution")
    parser.add_argument("--steps", type=int, default=10, help="warm-init Euler steps")
    parser.add_argument(
        "--refine-steps", type=int, default=20, help="refinement steps end to end (0: off)"
    )
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--fit-steps", type=int, default=300)
    parser.add_argument(
        "--families",
        default="revolution,box,superquadric,composite",
        help="one fitted shape per entry (without --ckpt)",
    )
    parser.add_argument("--val-shapes", type=int, default=2, help="val grasps with --ckpt")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--ckpt", help="a flow checkpoint (zoo fit recipes/cond_fm_contacts_warm.yaml)"
    )
    parser.add_argument("--threads", type=int, help="torch.set_num_threads (default: torch's)")
    parser.add_argument(
        "--bf16",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="time bf16 autocast beside fp32 (default: where the CPU computes bf16 natively, "
        "AVX-512 and up; on AVX2 it is emulated and about 3x slower than fp32)",
    )
    parser.add_argument(
        "--allocator",
        choices=("kept", "default"),
        default="kept",
        help="kept: freed memory stays in the process, as zoo's command line sets it "
        "(zoo.allocator); default: glibc's own",
    )
    args = parser.parse_args()
    if args.allocator == "kept":
        keep_freed_memory()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    R = args.resolution
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads, {R}^3 grid, "
        f"multires base {args.base}^3, {args.steps} Euler steps, {args.rounds} rounds; times are "
        f"median (best) ms; load average {os.getloadavg()[0]:.1f}; allocator {args.allocator}"
    )
    busy = os.getloadavg()[0] + torch.get_num_threads() - (os.cpu_count() or 1)
    if busy > 0.5:
        print(
            f"WARNING: other jobs hold about {busy:.1f} of the cores these "
            f"{torch.get_num_threads()} threads need: timings are noisy"
            + (
                ", and short parallel regions stall (the multires decode and the flow steps "
                "the most); rerun when the machine is idle or with --threads 1"
                if torch.get_num_threads() > 1
                else ""
            )
        )

    use_bf16 = args.bf16 if args.bf16 is not None else bf16_is_native()
    precisions = ("fp32", "bf16") if use_bf16 else ("fp32",)
    print()
    print(
        "| shape | precision | dense decode ms | multires decode ms | ratio decode | "
        "dense +mesh ms | multires +mesh ms | ratio +mesh | grid IoU vs fp32 dense | "
        "voxels differing | mesh-voxel IoU | multires points (of R^3) | per level (passes) |"
    )
    print("|" + "---|" * 13)
    results = []
    cases: list[tuple[Case, object, dict]] = []
    if args.ckpt:
        from pathlib import Path

        from zoo.systems.shape_from_grasp.sample import load_flow_task, val_grasp

        task = load_flow_task(Path(args.ckpt))
        for i in range(args.val_shapes):
            grasp, truth = val_grasp(task, i)
            z = task.generate(grasp_batch(grasp, 1), args.steps)
            truth_r = truth if truth.shape[0] == R else None
            cases.append((Case(f"val {i}", task.vae, z, truth_r), task, grasp))
            results.append(bench_case(cases[-1][0], args, use_bf16))
            case_rows(cases[-1][0], results[-1], args, use_bf16)
        print(f"checkpoint {args.ckpt}: val grasps 0..{len(cases) - 1}")
    else:
        for k, family in enumerate(args.families.split(",")):
            task = build_task()
            mesh = make_shape(family, np.random.default_rng(args.seed + k))
            oracle = OccupancyOracle(mesh)
            seconds = fit_decoder(task.vae, oracle, mesh, args.fit_steps, args.seed + k)
            truth = oracle.contains(grid_points(R)).reshape(R, R, R)
            grasp = simulated_grasp(mesh, oracle, args.seed + k)
            z = task.generate(grasp_batch(grasp, 1), args.steps)
            cases.append((Case(family, task.vae, z, truth), task, grasp))
            print(
                f"{family}: decoder fitted in {seconds:.0f} s ({args.fit_steps} steps), "
                f"{len(grasp['contacts'])} contacts, area {mesh.area:.2f}",
                flush=True,
            )
            results.append(bench_case(cases[-1][0], args, use_bf16))
            case_rows(cases[-1][0], results[-1], args, use_bf16)

    print()
    print(
        "| end to end, one grasp | precision | estimate ms | refine ms | multires decode ms | "
        "mesh ms | total ms | points |"
    )
    print("|---|---|---|---|---|---|---|---|")
    e2e = []
    for case, task, grasp in cases:
        t = bench_end_to_end(task, case.vae, grasp, args, use_bf16)
        e2e.append(t)
        for p in precisions:
            tp = t[p]
            print(
                f"| {case.name} | {p} | {both(tp['estimate'], 1)} | {both(tp['refine'], 1)} | "
                f"{both(tp['decode'], 1)} | "
                f"{both(tp['mesh'], 1)} | {both(tp['total'], 1)} | "
                f"{int(statistics.median(tp['points']))} |"
            )

    print()
    print(f"| design variant (fp32, {cases[0][0].name}) | points | grid IoU vs dense | decode ms |")
    print("|---|---|---|---|")
    for label, points, v_iou, v_ms in bench_variants(cases[0][0], args):
        print(f"| {label} | {points} | {v_iou:.4f} | {v_ms:.1f} |")

    print()
    print(f"| threads (fp32, {cases[0][0].name}) | dense decode ms | multires decode ms | ratio |")
    print("|---|---|---|---|")
    for threads, dense_ms, multi_ms in bench_threads(cases[0][0], args):
        print(f"| {threads} | {dense_ms:.0f} | {multi_ms:.1f} | {dense_ms / multi_ms:.1f}x |")

    print()
    print(
        "| shape | IoU dense vs true shape | exact-mesh band (fewest points) | "
        "R^3 / (base^3 + band) | multires points | R^3 / multires points | "
        "fp32 us/point dense | fp32 us/point multires | bf16 us/point multires |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for (case, _, _), res in zip(cases, results, strict=True):
        t = res["times"]
        points = res["stats"]["fp32/multires"].total_points
        floor = args.base**3 + res["exact_band"]
        bf = f"{1000 * ms(t['bf16/multires/decode']) / points:.2f}" if use_bf16 else "-"
        print(
            f"| {case.name} | {res['truth_iou']:.3f} | {res['exact_band']} | {R**3 / floor:.1f}x | "
            f"{points} | {R**3 / points:.1f}x | {1000 * ms(t['fp32/dense/decode']) / R**3:.2f} | "
            f"{1000 * ms(t['fp32/multires/decode']) / points:.2f} | {bf} |"
        )

    print()
    print(
        f"Goals: multires >= {GOALS['ratio']:.0f}x faster than dense (same decoder, same run; "
        f"judged on the lower of the median and best ratios), grid IoU >= {GOALS['iou']}, "
        f"end to end < {GOALS['latency_ms']:.0f} ms (median)."
    )
    for (case, _, _), res, t in zip(cases, results, e2e, strict=True):
        if res["exact_band"] == 0 or res["truth_iou"] < 0.5:
            print(
                f"- {case.name}: WARNING the decoded field has no real surface (IoU against the "
                f"true shape {res['truth_iou']:.3f}): its numbers flatter the multires decode; "
                + ("use a better-trained checkpoint" if args.ckpt else "raise --fit-steps")
            )
        for p in precisions:
            times = res["times"]
            median_speedup = ms(times[f"{p}/dense/decode"]) / ms(times[f"{p}/multires/decode"])
            best_speedup = best(times[f"{p}/dense/decode"]) / best(times[f"{p}/multires/decode"])
            # judged on the lower: a disturbed dense round must not make the goal look met
            speedup = min(median_speedup, best_speedup)
            grid_iou = res["grid_iou"][f"{p}/multires"]
            total = ms(t[p]["total"])
            best_total = best(t[p]["total"])
            verdict = [
                f"ratio {median_speedup:.1f}x (best {best_speedup:.1f}x) "
                f"{'met' if speedup >= GOALS['ratio'] else 'MISSED'}",
                f"IoU {grid_iou:.4f} {'met' if grid_iou >= GOALS['iou'] else 'MISSED'}",
                f"latency {total:.0f} ms (best {best_total:.0f}) "
                f"{'met' if total < GOALS['latency_ms'] else 'MISSED'}",
            ]
            print(f"- {case.name} ({p}): " + ", ".join(verdict))
            if speedup < GOALS["ratio"] or total >= GOALS["latency_ms"]:
                points = res["stats"][f"{p}/multires"].total_points
                floor = args.base**3 + res["exact_band"]
                us = 1000 * ms(times[f"{p}/multires/decode"]) / points
                print(
                    f"  bound: the dense mesh needs both ends of every edge crossing the surface "
                    f"decoded, {res['exact_band']} voxels at {R}^3 + {args.base**3} for the base, "
                    f"so at equal cost per point no refinement beats {R**3 / floor:.1f}x "
                    f"(this one decodes {points}: {R**3 / points:.1f}x); at {us:.2f} us a point "
                    f"the decode alone takes {points * us / 1000:.0f} ms, on top of the estimate "
                    f"({ms(t[p]['estimate']):.0f} ms) and marching cubes ({ms(t[p]['mesh']):.0f} ms)"
                )
    print(f"load average at the end {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
