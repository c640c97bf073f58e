"""The main job's compute, before and after issue 19, measured side by side in one process.

The main job's wall time on a shared 2-core machine swings with the machine's load (the same
VAE stage took 612 s and 1,143 s on the same day), so this script measures what the time is
made of, old and new settings alternating round by round so that neither gets a quieter machine:

- a VAE training step (batch 32, 512 points encoded and 512 decoded): the old decoder (latent
  into the first layer) and the new one (into every layer);
- a flow training step (batch 256, 32-d latents): the old ResMLP 512 x 4 with the VAE-encoded
  condition, the new ResMLP 256 x 4 with the PointNet condition;
- decoding one 32³ grid (the evaluation's unit of cost).

It prints each one's seconds and the projected stage times (steps x step time; grids decoded x
decode time; preparation, pictures and metrics not included), and the ratio new / old.

Usage: ``python benchmarks/main_job_cost.py [--rounds 3] [--steps 20]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import torch
import torch.nn.functional as F

from zoo.models.condition import Condition
from zoo.models.conditioners import PointNetEncoder
from zoo.models.denoisers import ResMLP
from zoo.models.encodings import SinusoidalEncoding
from zoo.models.vae import OccupancyVAE, decode_grid

#: (stage, steps or grids) of the main job, before and after: VAE 2,400 steps both; two flow
#: stages of 2,000 steps; grids decoded in evaluation: before, 100 shapes a split and 2 flow
#: rows + 2 baselines (main stage) and 1 + 2 (warm stage), VAE 300 x 2; after, every shape
#: (200 + 100) with the same rows
PLAN = {
    "old": {"vae": 2400, "flow": 2 * 2000, "grids": 200 * 4 + 200 * 3 + 300 * 2},
    "new": {"vae": 2400, "flow": 2 * 2000, "grids": 300 * 4 + 300 * 3 + 300 * 2},
}


def vae_step(every_layer: bool) -> Callable[[], None]:
    torch.manual_seed(0)
    vae = OccupancyVAE(32, 128, 4, SinusoidalEncoding(6), latent_every_layer=every_layer)
    opt = torch.optim.Adam(vae.parameters(), 1e-3)
    points, occ = torch.rand(32, 1024, 3) - 0.5, torch.rand(32, 1024) > 0.5

    def step() -> None:
        mu, logvar = vae.encode(points[:, :512], occ[:, :512])
        z = vae.sample_posterior(mu, logvar)
        bce = F.binary_cross_entropy_with_logits(
            vae.decode(points[:, 512:], z), occ[:, 512:].float()
        )
        loss = bce + 1e-4 * vae.kl(mu, logvar).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    return step


def flow_step(hidden: int, pointnet: bool) -> Callable[[], None]:
    torch.manual_seed(0)
    net = ResMLP(dim=32, cond_dim=128, hidden=hidden, blocks=4, time_dim=32, time_mode="film")
    encoder = PointNetEncoder("contacts", normals=True, cond_dim=128) if pointnet else None
    proj = torch.nn.Linear(32, 128)  # the VAE encoding's learned map (its latents precomputed)
    params = [*net.parameters(), *(encoder or proj).parameters()]
    opt = torch.optim.AdamW(params, 1e-3, fused=True)
    x1, mu_c = torch.randn(256, 32), torch.randn(256, 32)
    batch = {
        "contacts": torch.rand(256, 16, 3) - 0.5,
        "normals": F.normalize(torch.randn(256, 16, 3), dim=-1),
        "contact_mask": torch.rand(256, 16) > 0.3,
    }

    def step() -> None:
        cond = encoder(batch) if encoder is not None else Condition(pooled=proj(mu_c))
        x0, t = torch.randn_like(x1), torch.rand(256)
        xt = (1 - t[:, None]) * x0 + t[:, None] * x1
        loss = F.mse_loss(net(xt, t, cond), x1 - x0)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    return step


def decode_one(every_layer: bool) -> Callable[[], None]:
    vae = OccupancyVAE(32, 128, 4, SinusoidalEncoding(6), latent_every_layer=every_layer).eval()
    z = torch.randn(8, 32)
    return lambda: decode_grid(vae, z, 32)  # 8 grids a call


def seconds(fn: Callable[[], None], repeats: int) -> float:
    fn()  # warm-up
    start = time.perf_counter()
    for _ in range(repeats):
        fn()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=20, help="steps timed per measurement")
    args = parser.parse_args()
    cases = {
        ("old", "vae"): vae_step(False),
        ("new", "vae"): vae_step(True),
        ("old", "flow"): flow_step(512, pointnet=False),
        ("new", "flow"): flow_step(256, pointnet=True),
        ("old", "grids"): decode_one(False),
        ("new", "grids"): decode_one(True),
    }
    times: dict[tuple[str, str], list[float]] = {k: [] for k in cases}
    for _ in range(args.rounds):
        for key, fn in cases.items():
            per = seconds(fn, args.steps if key[1] != "grids" else 3)
            times[key].append(per / 8 if key[1] == "grids" else per)
    print(
        f"torch {torch.__version__}, {torch.get_num_threads()} threads; median of {args.rounds} rounds"
    )
    print(
        f"{'part':<8}{'old s/unit':>12}{'new s/unit':>12}{'old total s':>13}{'new total s':>13}{'ratio':>8}"
    )
    totals = {"old": 0.0, "new": 0.0}
    for part in ("vae", "flow", "grids"):
        row = {}
        for version in ("old", "new"):
            unit = statistics.median(times[(version, part)])
            row[version] = (unit, unit * PLAN[version][part])
            totals[version] += row[version][1]
        (ou, ot), (nu, nt) = row["old"], row["new"]
        print(f"{part:<8}{ou:>12.4f}{nu:>12.4f}{ot:>13.0f}{nt:>13.0f}{nt / ot:>8.2f}")
    old, new = totals["old"], totals["new"]
    print(f"{'total':<8}{'':>12}{'':>12}{old:>13.0f}{new:>13.0f}{new / old:>8.2f}")


if __name__ == "__main__":
    main()
