"""Occupancy VAE of the paper's Sec. III-B: a PointNet-style encoder of labelled points to a
Gaussian latent, and an MLP decoder of occupancy at query points given the latent."""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch
from torch import nn

from zoo.models.encodings import IdentityEncoding, PositionalEncoding
from zoo.registry import VAES


def mlp(in_features: int, hidden: int, layers: int) -> nn.Sequential:
    """``layers`` hidden layers of width ``hidden`` with ReLU: ``(..., in) -> (..., hidden)``."""
    modules: list[nn.Module] = []
    width = in_features
    for _ in range(layers):
        modules += [nn.Linear(width, hidden), nn.ReLU(inplace=True)]
        width = hidden
    return nn.Sequential(*modules)


#: decode without autograd in place (:meth:`OccupancyVAE._decode_in_place`); ``False`` only
#: to time the plain path beside it (``benchmarks/main_job_cost.py``)
IN_PLACE_DECODING = True


@VAES.register("occupancy")
class OccupancyVAE(nn.Module):
    """Occupancy VAE: labelled points -> ``q(z | points)`` and ``(query points, z) -> logits``.

    The encoder applies a per-point MLP to ``[encoding(p), 2 * occ - 1]``, pools over the points
    (max, as PointNet) and maps the pooled feature to the mean and log-variance of ``z``. The
    decoder applies an MLP to ``[encoding(p), z]``; its first layer computes the latent's part
    once per shape, which is the same function at a fraction of the cost for dense grids. With
    ``latent_every_layer`` every hidden layer of the decoder adds its own projection of ``z``
    (the latent concatenated to each layer's input, as DeepSDF's skip does once and Occupancy
    Networks' conditional batch norm does everywhere), again computed once per shape.

    Args:
        latent_dim: size of ``z`` (the paper's bottleneck is 32).
        hidden: width of every hidden layer, in encoder and decoder.
        layers: hidden layers in encoder and decoder (the paper's best model has 4 of 256).
        encoding: positional encoding of the coordinates (``None``: raw coordinates).
        pool: ``max`` (the paper's choice) or ``mean`` over the points.
        latent_every_layer: feed ``z`` to every hidden layer of the decoder, not only the first.

    Shapes:
        ``encode(points (B, N, 3), occ (B, N), mask (B, N) | None) -> (mu (B, D), logvar (B, D))``;
        ``decode(points (B, M, 3), z (B, D)) -> logits (B, M)``.

    Example:
        >>> vae = OccupancyVAE(latent_dim=8, hidden=32, layers=2)
        >>> mu, logvar = vae.encode(torch.rand(2, 100, 3) - 0.5, torch.rand(2, 100) > 0.5)
        >>> vae.decode(torch.rand(2, 50, 3) - 0.5, mu).shape
        torch.Size([2, 50])
    """

    zoo_kind = "vae"

    def __init__(
        self,
        latent_dim: int = 32,
        hidden: int = 256,
        layers: int = 4,
        encoding: PositionalEncoding | None = None,
        pool: Literal["max", "mean"] = "max",
        latent_every_layer: bool = False,
    ) -> None:
        super().__init__()
        if pool not in ("max", "mean"):
            raise ValueError(f"pool must be 'max' or 'mean', got {pool!r}")
        if layers < 1:
            raise ValueError(f"layers must be >= 1, got {layers}")
        if latent_dim < 1 or hidden < 1:
            raise ValueError(f"latent_dim and hidden must be >= 1, got {latent_dim}, {hidden}")
        self.latent_dim = latent_dim
        self.pool = pool
        self.encoding = encoding if encoding is not None else IdentityEncoding()
        enc_dim = self.encoding.out_features
        self.encoder = mlp(enc_dim + 1, hidden, layers)
        self.to_posterior = nn.Linear(hidden, 2 * latent_dim)
        self.decoder_points = nn.Linear(enc_dim, hidden)
        self.decoder_latent = nn.Linear(latent_dim, hidden, bias=False)
        self.decoder = nn.Sequential(
            nn.ReLU(), mlp(hidden, hidden, layers - 1), nn.Linear(hidden, 1)
        )
        #: each later hidden layer's projection of ``z`` (``latent_every_layer``), one Linear
        self.decoder_latent_layers = (
            nn.Linear(latent_dim, hidden * (layers - 1), bias=False)
            if latent_every_layer and layers > 1
            else None
        )

    def encode(
        self, points: torch.Tensor, occ: torch.Tensor, mask: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Posterior mean and log-variance ``(B, D)`` from points ``(B, N, 3)`` and occupancy
        ``(B, N)`` (bool or 0/1). ``mask (B, N)`` bool leaves the points where it is False out
        of the pool (a set of fewer than ``N`` points, padded); every set needs a valid point."""
        sign = occ.to(points.dtype)[..., None] * 2 - 1
        features = self.encoder(torch.cat([self.encoding(points), sign], dim=-1))
        if mask is None:
            pooled = features.amax(dim=1) if self.pool == "max" else features.mean(dim=1)
        elif self.pool == "max":
            pooled = features.masked_fill(~mask[..., None], float("-inf")).amax(dim=1)
        else:
            weights = mask[..., None].to(features.dtype)
            pooled = (features * weights).sum(dim=1) / weights.sum(dim=1).clamp(min=1)
        mu, logvar = self.to_posterior(pooled).chunk(2, dim=-1)
        return mu, logvar

    def decode(self, points: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Occupancy logits ``(B, M)`` at query points ``(B, M, 3)`` (or ``(M, 3)``, shared by
        every shape) for latents ``(B, D)``."""
        return self.decode_features(self.point_features(points), z)

    def point_features(self, points: torch.Tensor) -> torch.Tensor:
        """The decoder's first layer on the points alone, ``(..., M, hidden)``: shared by every
        latent, so a grid computes it once for all shapes."""
        return self.decoder_points(self.encoding(points))

    def decode_features(self, features: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """Logits ``(B, M)`` from :meth:`point_features` ``(B or 1, M, hidden)`` and ``z (B, D)``."""
        return self._decode(features + self.decoder_latent(z)[:, None, :], z, None)

    def _decode(
        self, first: torch.Tensor, z: torch.Tensor, index: torch.Tensor | None
    ) -> torch.Tensor:
        """Logits from the first layer's pre-activation ``first (..., hidden)``; the later
        layers' latent projections of ``z (B, D)`` are taken per shape (``index``: each row's
        shape, for gathered points; ``None``: ``first`` is ``(B, M, hidden)``)."""
        if self.decoder_latent_layers is None:
            return self.decoder(first).squeeze(-1)
        biases = self.decoder_latent_layers(z)
        linears = [m for m in self.decoder[1] if isinstance(m, nn.Linear)]
        if IN_PLACE_DECODING and not torch.is_grad_enabled():
            return self._decode_in_place(first, biases, index, linears)
        biases = biases[:, None, :] if index is None else biases[index]
        h = torch.relu(first)
        for linear, bias in zip(linears, biases.chunk(len(linears), dim=-1), strict=True):
            h = torch.relu(linear(h) + bias)
        return self.decoder[2](h).squeeze(-1)

    def _decode_in_place(
        self,
        first: torch.Tensor,
        biases: torch.Tensor,
        index: torch.Tensor | None,
        linears: list[nn.Linear],
    ) -> torch.Tensor:
        """:meth:`_decode` without autograd (decoding grids, evaluation): each layer one
        ``addmm`` with the shape's latent bias folded into the layer's bias, then ReLU in
        place; the same logits to float rounding (within 1e-6) at about half the time on a
        CPU, where the separate additions and activations of ``(M, hidden)`` tensors cost as
        much as the matrix products. ``first`` (a temporary) is overwritten."""
        parts = biases.chunk(len(linears), dim=-1)
        h = first.relu_()
        if index is not None:  # gathered points: a bias per row
            for linear, bias in zip(linears, parts, strict=True):
                h = linear(h).add_(bias[index]).relu_()
            return self.decoder[2](h).squeeze(-1)
        out = []
        for b, x in enumerate(h):  # (M, hidden) per shape: one fused product a layer
            for linear, bias in zip(linears, parts, strict=True):
                x = torch.addmm(linear.bias + bias[b], x, linear.weight.t()).relu_()
            out.append(self.decoder[2](x).squeeze(-1))
        return torch.stack(out)

    def decode_gathered(
        self, features: torch.Tensor, z: torch.Tensor, index: torch.Tensor
    ) -> torch.Tensor:
        """Logits ``(N,)`` of points of different shapes: :meth:`point_features` ``(N, hidden)``,
        latents ``z (B, D)`` and each point's shape ``index (N,)`` into ``z``. The latent's part
        of the first layer is computed once per shape and gathered per point."""
        return self._decode(features + self.decoder_latent(z)[index], z, index)

    @staticmethod
    def sample_posterior(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
        """Reparameterised sample ``mu + sigma * eps``, ``(B, D)``."""
        return mu + torch.randn_like(mu) * (0.5 * logvar).exp()

    @staticmethod
    def kl(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
        """KL(q(z | x) || N(0, I)) per shape, summed over latent dimensions: ``(B,)``."""
        return 0.5 * (mu.square() + logvar.exp() - 1 - logvar).sum(dim=-1)


def _voxel_centres(axis: torch.Tensor, start: int, stop: int) -> torch.Tensor:
    """Voxel centres ``start:stop`` of the flattened grid with ``axis (R,)`` on every side, in
    ``[x, y, z]`` order (``z`` fastest, as ``torch.meshgrid(..., indexing="ij")``): ``(stop -
    start, 3)``. A chunk of the grid costs its own points only, never the ``R^3`` grid's."""
    R = len(axis)
    index = torch.arange(start, stop, device=axis.device)
    return torch.stack([axis[index // (R * R)], axis[index // R % R], axis[index % R]], dim=-1)


@torch.no_grad()
def decode_grid(
    vae: OccupancyVAE, z: torch.Tensor, resolution: int, points_per_call: int = 65536
) -> torch.Tensor:
    """Occupancy probabilities on the ``resolution^3`` voxel centres of the cube [-0.5, 0.5]^3.

    Memory is bounded by the output and ``points_per_call``: the query points are built chunk
    by chunk (``_voxel_centres``), never all ``R^3`` at once, and a decoder call holds about
    five ``(points_per_call, hidden)`` float tensors (320 MiB at the defaults and ``hidden``
    256). A 256^3 grid of the paper-size decoder peaks under 1 GiB of resident memory
    (``benchmarks/memory.py``).

    Args:
        vae: the decoder to query.
        z: latents ``(B, D)``.
        resolution: voxels per side ``R``.
        points_per_call: query points per decoder call, all shapes of the call together; bounds
            the activations' memory (``points_per_call * hidden`` floats a layer).

    Returns:
        ``(B, R, R, R)`` probabilities indexed ``[b, x, y, z]``.
    """
    if points_per_call < 1:
        raise ValueError(f"points_per_call must be >= 1, got {points_per_call}")
    axis = (torch.arange(resolution, device=z.device, dtype=z.dtype) + 0.5) / resolution - 0.5
    n = resolution**3
    chunk = min(n, points_per_call)
    shapes = max(1, points_per_call // chunk)
    out = torch.empty(len(z), n, device=z.device, dtype=z.dtype)
    for i in range(0, n, chunk):
        features = vae.point_features(_voxel_centres(axis, i, min(i + chunk, n))[None])
        for b in range(0, len(z), shapes):
            logits = vae.decode_features(features, z[b : b + shapes])
            out[b : b + shapes, i : i + chunk] = torch.sigmoid(logits)
    return out.reshape(len(z), resolution, resolution, resolution)


@torch.no_grad()
def encode_shapes(
    vae: OccupancyVAE,
    points: np.ndarray,
    occ: np.ndarray,
    device: torch.device,
    points_per_call: int = 65536,
) -> torch.Tensor:
    """Posterior means ``(S, D)`` of shapes from their query points ``(S, P, 3)`` and occupancy
    ``(S, P)`` (numpy arrays, as a prepared split holds them), a bounded number of points a
    call.

    Args:
        points_per_call: query points per encoder call, all shapes of the call together
            (``points_per_call // P`` shapes, at least one); bounds the activations' memory
            (``points_per_call * hidden`` floats a layer), whatever the number of shapes.
    """
    if points_per_call < 1:
        raise ValueError(f"points_per_call must be >= 1, got {points_per_call}")
    shapes = max(1, points_per_call // max(1, points.shape[1]))
    out = []
    for i in range(0, len(points), shapes):
        p = torch.from_numpy(points[i : i + shapes]).to(device)
        o = torch.from_numpy(occ[i : i + shapes]).to(device)
        out.append(vae.encode(p, o)[0])
    return torch.cat(out)
