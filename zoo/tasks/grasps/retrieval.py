"""The retrieval baseline of the evaluation table: the training shape that fits a grasp best."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class ContactRetrieval:
    """The nearest training shape by contact fit: the shape whose surface samples lie closest,
    on average, to a grasp's contacts.

    Args:
        surfaces: surface samples ``(S, N, 3)`` of the training shapes.
    """

    def __init__(self, surfaces: np.ndarray) -> None:
        self.trees = [cKDTree(s) for s in surfaces]

    def query(self, contacts: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Indices ``(B,)`` of the best-fitting training shapes for ``contacts (B, K, 3)`` with
        ``mask (B, K)`` (padded contacts left out)."""
        B, K, _ = contacts.shape
        flat = contacts.reshape(-1, 3)
        weights = mask.reshape(B, K).astype(np.float64)
        weights /= np.maximum(weights.sum(1, keepdims=True), 1)
        scores = np.stack(
            [(tree.query(flat)[0].reshape(B, K) * weights).sum(1) for tree in self.trees], axis=1
        )
        return scores.argmin(axis=1)
