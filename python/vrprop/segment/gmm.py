"""Per-section colour models (paper §3.2): a Gaussian mixture with K = 2 components per coloured
section, fitted by EM (scikit-learn) to the RGB values of that section's pixels in rendered samples."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SectionGMM:
    """A K-component Gaussian mixture of a section's colour (RGB 0-255), fitted by EM."""

    weights: np.ndarray      # (K,)
    means: np.ndarray        # (K, 3)
    covariances: np.ndarray  # (K, 3, 3)


def fit_section_gmms(rgb: np.ndarray, labels: np.ndarray, n_sections: int, k: int = 2, max_pixels: int = 50_000,
                     seed: int = 0) -> list[SectionGMM]:
    """rgb (N, H, W, 3) uint8 and labels (N, H, W) (0 = background, 1 + section) -> one GMM per section."""
    from sklearn.mixture import GaussianMixture  # slow to import; only training needs it
    rng = np.random.default_rng(seed)
    flat_rgb, flat_labels = rgb.reshape(-1, 3), labels.reshape(-1)
    gmms = []
    for s in range(n_sections):
        pixels = flat_rgb[flat_labels == s + 1].astype(np.float64)
        if len(pixels) < 10 * k:
            raise ValueError(f"section {s}: only {len(pixels)} pixels to fit a {k}-component mixture; render more samples")
        if len(pixels) > max_pixels:
            pixels = pixels[rng.choice(len(pixels), max_pixels, replace=False)]
        g = GaussianMixture(k, covariance_type="full", reg_covar=1.0, random_state=seed).fit(pixels)
        gmms.append(SectionGMM(g.weights_, g.means_, g.covariances_))
    return gmms
