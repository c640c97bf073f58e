"""The retrieval baseline of the evaluation table: the training shape that fits a grasp best."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class ContactRetrieval:
    """The nearest training shape by contact fit: the shape whose surface samples lie closest,
    on average, to a grasp's contacts.

    A query costs a loop over the shapes' k-d trees whatever its batch (at 1,800 shapes about
    0.1 s of Python), so ask for many grasps at once.

    Args:
        surfaces: surface samples ``(S, N, 3)`` of the training shapes.
    """

    def __init__(self, surfaces: np.ndarray) -> None:
        self.trees = [cKDTree(s) for s in surfaces]

    def query(self, contacts: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Indices ``(B,)`` of the best-fitting training shapes for ``contacts (B, K, 3)`` with
        ``mask (B, K)`` (padded contacts left out)."""
        B, K, _ = contacts.shape
        mask = mask.reshape(B, K).astype(bool)
        real = contacts[mask]  # only the real contacts are queried: padding weighs nothing
        item = np.nonzero(mask)[0]
        weights = 1.0 / np.maximum(mask.sum(1), 1)[item]
        scores = np.zeros((B, len(self.trees)))
        for s, tree in enumerate(self.trees):
            scores[:, s] = np.bincount(item, tree.query(real)[0] * weights, minlength=B)
        return scores.argmin(axis=1)
