"""The thermal renderer's frame as it was before the background table (issue 15): a float64 radiance
image filled with the background, a mask of touched pixels, and one pass over every pixel that
inverts the band model, adds the noise quantile and encodes. Kept only as the independent path the
tests compare the package's frames against, byte for byte (the disc geometry, the band tables, the
noise bits and the quantiles are the package's: unchanged, and what the two paths share).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ballistic_sim.observation.thermal import NORMAL_QUANTILES, _box_area, noise_bits


@njit(cache=True)
def _composite(L, touched, u, v, rad, Lb, order):
    H, W = L.shape
    for k in order:
        uc, vc, r, lb = u[k], v[k], rad[k], Lb[k]
        if not (r > 0.0) or not (uc == uc) or not (vc == vc):
            continue
        c0 = max(int(math.floor(uc - r + 0.5)), 0)
        c1 = min(int(math.floor(uc + r + 0.5)), W - 1)
        r0 = max(int(math.floor(vc - r + 0.5)), 0)
        r1 = min(int(math.floor(vc + r + 0.5)), H - 1)
        r2 = r * r
        for row in range(r0, r1 + 1):
            y0 = row - 0.5 - vc
            for col in range(c0, c1 + 1):
                x0 = col - 0.5 - uc
                nx = max(x0, min(0.0, x0 + 1.0))
                ny = max(y0, min(0.0, y0 + 1.0))
                if nx * nx + ny * ny >= r2:
                    continue
                fx = max(abs(x0), abs(x0 + 1.0))
                fy = max(abs(y0), abs(y0 + 1.0))
                if fx * fx + fy * fy <= r2:
                    f = 1.0
                else:
                    f = min(_box_area(x0, x0 + 1.0, y0, y0 + 1.0, r), 1.0)
                    if f <= 0.0:
                        continue
                L[row, col] = (1.0 - f) * L[row, col] + f * lb
                touched[row, col] = 1


@njit(cache=True)
def _finish(L, touched, T_bg, L_table, T_table, bits, quantiles, sigma, scale, out_T, out_counts):
    Lf, tf = L.ravel(), touched.ravel()
    of, oc = out_T.ravel(), out_counts.ravel()
    n = L_table.size
    noisy = bits.size > 0
    counts = oc.size > 0
    inv = 1.0 / scale
    for i in range(Lf.size):
        if tf[i] == 0:
            T = T_bg
        else:
            x = Lf[i]
            k = np.searchsorted(L_table, x)
            if k <= 0:
                T = T_table[0]
            elif k >= n:
                T = T_table[n - 1]
            else:
                a = (x - L_table[k - 1]) / (L_table[k] - L_table[k - 1])
                T = T_table[k - 1] + a * (T_table[k] - T_table[k - 1])
        if noisy:
            T += sigma * quantiles[(bits[i >> 2] >> np.uint64(16 * (i & 3))) & np.uint64(0xFFFF)]
        if counts:
            c = math.floor(T * inv + 0.5)
            oc[i] = 0 if c < 0 else (65535 if c > 65535 else c)
        else:
            of[i] = T


def reference_radiance(renderer, positions, diameters, temperatures) -> tuple[np.ndarray, np.ndarray]:
    """In-band radiance image (H, W) and the touched mask, as ``radiance_image`` made them."""
    uv, radius, depth = renderer.discs(positions, diameters)
    L = np.full(renderer.shape, renderer.background_radiance)
    touched = np.zeros(renderer.shape, dtype=np.uint8)
    if len(depth):
        Lb = (renderer.emissivity * renderer.band.radiance(np.broadcast_to(temperatures, depth.shape))
              + (1.0 - renderer.emissivity) * renderer.background_radiance)
        order = np.argsort(-np.where(depth > 0, depth, -np.inf), kind="stable")
        order = order[depth[order] > 0]
        _composite(L, touched, np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1]),
                   np.ascontiguousarray(radius), np.ascontiguousarray(Lb, dtype=float), order)
    return L, touched


def reference_render(renderer, positions, diameters, temperatures, rng=None) -> np.ndarray:
    """The encoded frame (uint16 counts for 16UC1, float32 K for 32FC1), noise drawn from ``rng``."""
    shape = renderer.shape
    bits = (noise_bits(rng, shape[0] * shape[1]) if rng is not None and renderer.netd > 0
            else np.zeros(0, np.uint64))
    L, touched = reference_radiance(renderer, positions, diameters, temperatures)
    counts = renderer.encoding == "16UC1"
    T = np.empty(shape if not counts else (0, 0), dtype=np.float32)
    C = np.empty(shape if counts else (0, 0), dtype=np.uint16)
    _finish(L, touched, renderer.background_temperature, renderer.band.L, renderer.band.T, bits, NORMAL_QUANTILES,
            renderer.netd, renderer.kelvin_per_count, T, C)
    return C if counts else T
