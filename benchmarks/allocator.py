"""What keeping freed memory (:mod:`zoo.allocator`) saves: glibc's default against zoo's setting,
side by side in one run.

Two workloads of the main job, each in a fresh process so that each allocator setting starts
alike, the settings alternating round by round:

- **VAE step**: training steps of ``recipes/vae_occupancy.yaml``'s decoder size (32 shapes of
  512 encoded and 512 decoded points, hidden 128, 4 layers, the latent at every layer, Adam);
- **grid decode**: 64^3 grids of 8 latents through :func:`zoo.models.vae.decode_grid`
  without autograd, as the evaluation decodes every shape.

Prints each workload's median milliseconds, page faults and system seconds a repetition for
both settings and the ratio (kept / default).

    python benchmarks/allocator.py [--rounds 3] [--steps 40] [--workloads vae_step grid_decode]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SETTINGS = {"default": "0", "kept": "1"}
WORKLOADS = ("vae_step", "grid_decode")


def workload(name: str, steps: int) -> dict[str, float]:
    """Run ``steps`` repetitions of workload ``name`` here (after two to warm up): median ms,
    minor page faults and system seconds a repetition."""
    import resource
    import time

    import torch

    from zoo.allocator import keep_freed_memory
    from zoo.models.encodings import SinusoidalEncoding
    from zoo.models.vae import OccupancyVAE, decode_grid

    applied = keep_freed_memory()
    torch.manual_seed(0)
    vae = OccupancyVAE(32, 128, 4, SinusoidalEncoding(n_freqs=6), latent_every_layer=True)
    if name == "vae_step":
        opt = torch.optim.Adam(vae.parameters(), 1e-3)
        points, occ = torch.rand(32, 1024, 3) - 0.5, torch.rand(32, 1024) > 0.5

        def once() -> None:
            mu, logvar = vae.encode(points[:, :512], occ[:, :512])
            z = vae.sample_posterior(mu, logvar)
            logits = vae.decode(points[:, 512:], z)
            loss = torch.nn.functional.binary_cross_entropy_with_logits(
                logits, occ[:, 512:].float()
            )
            opt.zero_grad()
            (loss + 1e-4 * vae.kl(mu, logvar).mean()).backward()
            opt.step()
    else:
        z = torch.randn(8, 32)

        def once() -> None:
            with torch.no_grad():
                decode_grid(vae, z, 64)

    for _ in range(2):
        once()
    times, faults, system = [], [], []
    for _ in range(steps):
        before = resource.getrusage(resource.RUSAGE_SELF)
        start = time.perf_counter()
        once()
        times.append((time.perf_counter() - start) * 1e3)
        after = resource.getrusage(resource.RUSAGE_SELF)
        faults.append(after.ru_minflt - before.ru_minflt)
        system.append(after.ru_stime - before.ru_stime)
    return {
        "applied": applied,
        "ms": statistics.median(times),
        "faults": statistics.median(faults),
        "system_s": statistics.fmean(system),
    }


def in_child(name: str, steps: int, setting: str) -> dict[str, float]:
    env = {**os.environ, "ZOO_KEEP_FREED_MEMORY": SETTINGS[setting], "PYTHONPATH": str(REPO)}
    code = (
        "import json, sys; sys.path.insert(0, sys.argv[1]); from allocator import workload; "
        "print(json.dumps(workload(sys.argv[2], int(sys.argv[3]))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(Path(__file__).parent), name, str(steps)],
        env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=40, help="repetitions a process")
    parser.add_argument("--workloads", nargs="+", default=list(WORKLOADS), choices=WORKLOADS)
    args = parser.parse_args()
    print(f"{'workload':<12} {'setting':<8} {'ms':>8} {'faults':>8} {'sys s':>7}")
    for name in args.workloads:
        runs: dict[str, list[dict[str, float]]] = {s: [] for s in SETTINGS}
        for _ in range(args.rounds):
            for setting in SETTINGS:
                runs[setting].append(in_child(name, args.steps, setting))
        medians = {}
        for setting, results in runs.items():
            if setting == "kept" and not all(r["applied"] for r in results):
                sys.exit("this C library has no mallopt (not glibc): nothing to compare")
            ms = statistics.median(r["ms"] for r in results)
            faults = statistics.median(r["faults"] for r in results)
            system = statistics.fmean(r["system_s"] for r in results)
            medians[setting] = ms
            print(f"{name:<12} {setting:<8} {ms:>8.1f} {faults:>8.0f} {system:>7.3f}")
        print(f"{name:<12} {'ratio':<8} {medians['kept'] / medians['default']:>8.2f}")


if __name__ == "__main__":
    main()
