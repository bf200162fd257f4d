"""Hot-bomb detection in one thermal frame.

Pixels hotter than the background by ``threshold`` K are grouped into 8-connected components
(``scipy.ndimage.label``). Each component's position is the centroid of its pixels and their 1-pixel
ring weighted by the excess in-band radiance L - L_bg: excess radiance is proportional to the
fraction of the pixel a bomb covers, so this is the centroid of the covered area (up to the
within-pixel offset of each piece, < 0.05 px for a disc), and the ring catches the faint edge pixels
the threshold cuts off. Also per component: the peak brightness temperature (a lower bound on the
bomb's temperature when the bomb covers no full pixel) and the apparent diameter of the disc whose
area is the excess radiance over the peak pixel's excess, 2 sqrt(A / pi) (exact while the peak
pixel is fully covered; an overestimate for sub-pixel bombs).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from .thermal import band_model

__all__ = ["Detections", "detect"]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Detections:
    u: np.ndarray  # (n,) column (px, pixel centres at integers)
    v: np.ndarray  # (n,) row
    temperature: np.ndarray  # (n,) peak brightness temperature (K)
    apparent_diameter: np.ndarray  # (n,) px
    pixels: np.ndarray  # (n,) pixels above threshold

    def __len__(self) -> int:
        return len(self.u)

    @classmethod
    def empty(cls) -> "Detections":
        z = np.zeros(0)
        return cls(z, z, z, z, np.zeros(0, np.int64))


def detect(temperature: np.ndarray, background: float | None = None, threshold: float = 5.0,
           band_um=(7.5, 14.0), min_pixels: int = 1) -> Detections:
    """Bombs in a brightness-temperature image (K). ``background``: T_bg (K), default the image median."""
    T = np.asarray(temperature, dtype=np.float64)
    t_bg = float(np.median(T)) if background is None else float(background)
    hot = T > t_bg + threshold
    labels, n = ndimage.label(hot, structure=_EIGHT)
    if n == 0:
        return Detections.empty()
    H, W = T.shape
    flat_labels = labels.ravel()
    hot_idx = np.flatnonzero(flat_labels)
    pixels = np.bincount(flat_labels[hot_idx], minlength=n + 1)
    # support = each component plus its 1-pixel ring (a ring pixel joins its largest-label neighbour;
    # it never takes another component's own pixels)
    padded = np.pad(labels, 1)
    support_mask = np.zeros((H + 2, W + 2), dtype=bool)
    hr, hc = np.divmod(hot_idx, W)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            support_mask[hr + 1 + dr, hc + 1 + dc] = True
    sr, sc = np.nonzero(support_mask[1:-1, 1:-1])
    lab = padded[sr + 1, sc + 1]
    ring = lab == 0
    best = np.zeros(int(ring.sum()), dtype=labels.dtype)
    rr, rc = sr[ring] + 1, sc[ring] + 1
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            np.maximum(best, padded[rr + dr, rc + dc], out=best)
    lab[ring] = best
    band = band_model(band_um)
    excess = band.radiance(T[sr, sc]) - band.radiance(t_bg)
    w = np.bincount(lab, excess, minlength=n + 1)
    v = np.bincount(lab, excess * sr, minlength=n + 1)
    u = np.bincount(lab, excess * sc, minlength=n + 1)
    peak = np.full(n + 1, -np.inf)
    np.maximum.at(peak, flat_labels[hot_idx], T.ravel()[hot_idx])
    keep = np.flatnonzero(pixels >= max(min_pixels, 1))
    keep = keep[keep > 0]
    if len(keep) == 0:
        return Detections.empty()
    w, peak = w[keep], peak[keep]
    peak_excess = band.radiance(peak) - band.radiance(t_bg)
    area = np.maximum(w, 0.0) / peak_excess
    return Detections(u=u[keep] / w, v=v[keep] / w, temperature=peak,
                      apparent_diameter=2.0 * np.sqrt(area / np.pi), pixels=pixels[keep].astype(np.int64))
