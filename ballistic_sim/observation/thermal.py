"""Virtual thermal camera: bombs as discs on a uniform background, mixed in in-band radiance.

Band model. A pixel measures the in-band radiance L(T) = integral over the band [l1, l2] of Planck's
B_lambda(T) (default LWIR 7.5-14 um, a microbolometer's band), taken as flat spectral response. The
image is reported as brightness temperature T = L^-1(pixel radiance). L is tabulated once per band on
a 0.5 K grid from 50 K to 4000 K (Simpson's rule over 400 wavelengths) and interpolated linearly both
ways, so the round trip T -> L -> T is good to ~1e-3 K.

Scene model. A pixel (c, r) covers [c - 1/2, c + 1/2] x [r - 1/2, r + 1/2]. A bomb is the projected disc
(centre and radius from ``PinholeCamera``); its exact area of overlap with each pixel (closed form,
no supersampling) gives the fraction f it covers. Bombs are composited far to near
(painter's order): L <- (1 - f) L + f L_bomb, so a nearer bomb hides a farther one where it covers
the pixel. L_bomb = eps L(T_bomb) + (1 - eps) L(T_bg) (grey body reflecting the background);
the background is uniform at T_bg (sky / cold flank).

Sensor model. White Gaussian noise of std NETD (K) on every pixel's brightness temperature, from a
seeded ``numpy.random.Generator``: 16 random bits per pixel pick one of 65536 equiprobable normal
quantiles (inverse CDF; tails cut at 4.3 sigma), four pixels per 64-bit draw, which is ~5x cheaper
than a normal draw per pixel; then the encoding: 16UC1 counts = round(T / kelvin_per_count)
(offset 0 K, clipped to 0..65535) or 32FC1 kelvin.

Cost. A pixel no disc touches reads a function of its 16 noise bits alone, so it is looked up in a
table of those 65536 readings, made once per renderer by the same steps; only the pixels that discs
touch (a list kept while compositing, ~1 % of a Table 2 frame) are composited, inverted and noised one
by one. The bytes are those of the previous renderer, which filled a float64 radiance image and
inverted every pixel (tests/thermal_reference.py keeps it; tests/test_thermal_equivalence.py).
"""
from __future__ import annotations

import math
import os
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Iterable, Iterator, TypeVar

import numpy as np
from numba import njit

from .camera import PinholeCamera

__all__ = ["BandModel", "ThermalRenderer", "disc_coverage", "encode", "decode", "band_model", "render_in_order",
           "render_threads"]
T = TypeVar("T")

H_PLANCK = 6.62607015e-34
C_LIGHT = 2.99792458e8
K_BOLTZMANN = 1.380649e-23
T_TABLE = np.arange(50.0, 4000.0 + 0.25, 0.5)


class BandModel:
    """In-band blackbody radiance L(T) (W m^-2 sr^-1) over ``band_um`` and its inverse, tabulated."""

    def __init__(self, band_um=(7.5, 14.0), n_wavelengths: int = 401):
        l1, l2 = (float(b) for b in band_um)
        self.band_um = (l1, l2)
        lam = np.linspace(l1, l2, n_wavelengths | 1) * 1e-6  # odd count for Simpson's rule
        T = T_TABLE[:, None]
        with np.errstate(over="ignore"):
            b = 2 * H_PLANCK * C_LIGHT**2 / lam**5 / np.expm1(H_PLANCK * C_LIGHT / (lam * K_BOLTZMANN * T))
        h = lam[1] - lam[0]
        w = np.ones(lam.size)
        w[1:-1:2], w[2:-1:2] = 4.0, 2.0
        self.T = T_TABLE
        self.L = (b @ w) * h / 3.0
        if not np.all(np.diff(self.L) > 0):
            raise ValueError(f"band {band_um} um: in-band radiance is not increasing over {T_TABLE[0]}-{T_TABLE[-1]} K")

    def radiance(self, T):
        return np.interp(T, self.T, self.L)

    def temperature(self, L):
        return np.interp(L, self.L, self.T)


_BANDS: dict[tuple[float, float], BandModel] = {}


def band_model(band_um=(7.5, 14.0)) -> BandModel:
    key = (float(band_um[0]), float(band_um[1]))
    if key not in _BANDS:
        _BANDS[key] = BandModel(key)
    return _BANDS[key]


# -- exact disc / pixel overlap ------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _g(x, h, r):
    # integral of (sqrt(r^2 - x^2) - h) dx
    return 0.5 * (x * math.sqrt(max(r * r - x * x, 0.0)) + r * r * math.asin(min(max(x / r, -1.0), 1.0))) - h * x


@njit(cache=True, inline="always")
def _above(x0, x1, h, r):
    # area of the disc (centre 0, radius r) with x0 <= X <= x1 and Y >= h, for h >= 0
    if h >= r:
        return 0.0
    s = math.sqrt(r * r - h * h)
    a = min(max(x0, -s), s)
    b = min(max(x1, -s), s)
    return _g(b, h, r) - _g(a, h, r)


@njit(cache=True, inline="always")
def _up(x0, x1, h, r):
    if h >= 0.0:
        return _above(x0, x1, h, r)
    return 2.0 * _above(x0, x1, 0.0, r) - _above(x0, x1, -h, r)


@njit(cache=True)
def _box_area(x0, x1, y0, y1, r):
    """Area of the disc (centre 0, radius r) inside [x0, x1] x [y0, y1]."""
    return max(_up(x0, x1, y0, r) - _up(x0, x1, y1, r), 0.0)


@njit(cache=True, nogil=True)
def _composite(slot, L, where, u, v, rad, Lb, L_bg, order):
    """Composite the discs ``order`` (far to near) over the background radiance ``L_bg``, keeping only
    the pixels they touch: the n-th pixel touched (flat index ``where[n]``) has radiance ``L[n]``, and
    ``slot`` (zero for untouched pixels) holds n + 1 at that pixel. Returns how many were touched."""
    H, W = slot.shape
    n = 0
    for k in order:
        uc, vc, r, lb = u[k], v[k], rad[k], Lb[k]
        if not (r > 0.0) or not (uc == uc) or not (vc == vc):
            continue
        c0 = max(int(math.floor(uc - r + 0.5)), 0)
        c1 = min(int(math.floor(uc + r + 0.5)), W - 1)
        r0 = max(int(math.floor(vc - r + 0.5)), 0)
        r1 = min(int(math.floor(vc + r + 0.5)), H - 1)
        r2 = r * r
        for col in range(c0, c1 + 1):  # by columns: a column's pixels share their x edges
            x0 = col - 0.5 - uc
            x1 = x0 + 1.0
            half = math.nan  # _above(x0, x1, 0, r), which _up takes below the centre: once per column
            edge = math.nan  # the last y edge whose _up is known (a row's top is the last row's bottom
            up_edge = 0.0  # when the two round alike), and that _up: the values _box_area would compute
            for row in range(r0, r1 + 1):
                y0 = row - 0.5 - vc
                # nearest and farthest points of the pixel from the centre: skip the closed form
                # for pixels wholly outside or inside the disc
                nx = max(x0, min(0.0, x0 + 1.0))
                ny = max(y0, min(0.0, y0 + 1.0))
                if nx * nx + ny * ny >= r2:
                    continue
                fx = max(abs(x0), abs(x0 + 1.0))
                fy = max(abs(y0), abs(y0 + 1.0))
                if fx * fx + fy * fy <= r2:
                    f = 1.0
                else:
                    y1 = y0 + 1.0
                    if (y0 < 0.0 or y1 < 0.0) and half != half:
                        half = _above(x0, x1, 0.0, r)
                    if y0 == edge and y0 != 0.0:  # the same _up (a zero edge recomputed: its sign)
                        up0 = up_edge
                    else:
                        up0 = _above(x0, x1, y0, r) if y0 >= 0.0 else 2.0 * half - _above(x0, x1, -y0, r)
                    up1 = _above(x0, x1, y1, r) if y1 >= 0.0 else 2.0 * half - _above(x0, x1, -y1, r)
                    edge, up_edge = y1, up1
                    f = min(max(up0 - up1, 0.0), 1.0)  # _box_area(x0, x1, y0, y1, r), clipped to 1
                    if f <= 0.0:
                        continue
                k = slot[row, col] - 1
                if k >= 0:
                    L[k] = (1.0 - f) * L[k] + f * lb
                else:
                    L[n] = (1.0 - f) * L_bg + f * lb
                    where[n] = row * W + col
                    n += 1
                    slot[row, col] = n
    return n


@njit(cache=True)
def _coverage(H, W, u, v, r):
    out = np.zeros((H, W))
    c0 = max(int(math.floor(u - r + 0.5)), 0)
    c1 = min(int(math.floor(u + r + 0.5)), W - 1)
    r0 = max(int(math.floor(v - r + 0.5)), 0)
    r1 = min(int(math.floor(v + r + 0.5)), H - 1)
    for row in range(r0, r1 + 1):
        for col in range(c0, c1 + 1):
            out[row, col] = _box_area(col - 0.5 - u, col + 0.5 - u, row - 0.5 - v, row + 0.5 - v, r)
    return out


def _normal_quantiles() -> np.ndarray:
    from scipy.special import ndtri

    q = ndtri((np.arange(65536) + 0.5) / 65536)
    return (q / q.std()).astype(np.float32)  # unit variance exactly


NORMAL_QUANTILES = _normal_quantiles()


def noise_bits(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random 64-bit words for ``n`` pixels (16 bits each)."""
    return rng.bit_generator.random_raw((n + 3) // 4)


def pixel_bits(bits: np.ndarray, n: int) -> np.ndarray:
    """The 16 bits of each of ``n`` pixels: pixel i's are (bits[i // 4] >> 16 (i % 4)) & 0xFFFF, the
    words' little-endian uint16 halves (a view on a little-endian machine)."""
    return np.asarray(bits, dtype="<u8").view("<u2")[:n]


_SEARCH_STEPS = T_TABLE.size.bit_length()  # halvings of a band table: a constant, so the loop unrolls


@njit(cache=True, inline="always")
def _lower_bound(a, x):
    """``np.searchsorted(a, x)`` for an increasing ``a`` without NaN (NaN goes last, as numpy sorts it),
    without branches to mispredict: the first k with a[k] >= x."""
    if x != x:
        return a.size
    base = 0
    n = a.size
    for _ in range(_SEARCH_STEPS):  # (n stays 1 once there: a spare halving changes nothing)
        half = n >> 1
        base = base + half if a[base + half] < x else base
        n -= half
    while n > 1:  # for arrays longer than a band table
        half = n >> 1
        base = base + half if a[base + half] < x else base
        n -= half
    return base + (a[base] < x)


@njit(cache=True, inline="always")
def _temperature(x, L_table, T_table):
    """Brightness temperature of in-band radiance ``x``: the table inverted, clamped at its ends."""
    n = L_table.size
    k = _lower_bound(L_table, x)
    if k <= 0:
        return T_table[0]
    if k >= n:
        return T_table[n - 1]
    a = (x - L_table[k - 1]) / (L_table[k] - L_table[k - 1])
    return T_table[k - 1] + a * (T_table[k] - T_table[k - 1])


@njit(cache=True, inline="always")
def _count(T, inv):
    c = math.floor(T * inv + 0.5)
    return 0 if c < 0 else (65535 if c > 65535 else c)


@njit(cache=True)
def _background_table(T_bg, quantiles, sigma, scale, counts, out):
    """What an untouched pixel reports for each value of its 16 noise bits (``quantiles`` empty: the one
    value without noise), by the same steps as a touched pixel after its temperature."""
    inv = 1.0 / scale
    for b in range(out.size):
        T = T_bg
        if quantiles.size:
            T += sigma * quantiles[b]
        if counts:
            out[b] = _count(T, inv)
        else:
            out[b] = T


@njit(cache=True, nogil=True)
def _sensor(L, where, n_touched, L_table, T_table, noise, quantiles, sigma, scale, table, counts, out):
    """The frame ``out``: an untouched pixel is the entry of ``table`` that its 16 noise bits ``noise``
    pick (a function of those bits only), the k-th touched pixel (``where[k]``) is computed from its
    radiance ``L[k]``: brightness temperature, noise, then 16UC1 counts (``counts``) or kelvin."""
    of = out.ravel()
    if noise.size:
        for i in range(of.size):
            of[i] = table[noise[i]]
    else:
        of[:] = table[0]
    inv = 1.0 / scale
    for k in range(n_touched):
        i = where[k]
        T = _temperature(L[k], L_table, T_table)
        if noise.size:
            T += sigma * quantiles[noise[i]]
        if counts:
            of[i] = _count(T, inv)
        else:
            of[i] = T


def disc_coverage(shape, u: float, v: float, r: float) -> np.ndarray:
    """Fraction of each pixel of an image of ``shape`` covered by the disc (u, v, r) (px)."""
    return _coverage(int(shape[0]), int(shape[1]), float(u), float(v), float(r))


def encode(T: np.ndarray, encoding: str = "16UC1", kelvin_per_count: float = 0.04) -> np.ndarray:
    """Brightness temperature (K) -> the sensor's encoding (16UC1 counts = round(T / scale), or 32FC1 K)."""
    if encoding == "32FC1":
        return np.asarray(T, dtype=np.float32)
    if encoding == "16UC1":
        return np.clip(np.rint(np.asarray(T) / kelvin_per_count), 0, 65535).astype(np.uint16)
    raise ValueError(f"encoding must be 16UC1 or 32FC1, got {encoding!r}")


def decode(image: np.ndarray, encoding: str = "16UC1", kelvin_per_count: float = 0.04) -> np.ndarray:
    """The sensor's encoding -> brightness temperature (K, float64)."""
    if encoding == "32FC1":
        return np.asarray(image, dtype=np.float64)
    if encoding == "16UC1":
        return np.asarray(image, dtype=np.float64) * kelvin_per_count
    raise ValueError(f"encoding must be 16UC1 or 32FC1, got {encoding!r}")


class ThermalRenderer:
    """Renders airborne bombs as seen by ``camera`` (see the module docstring for the models)."""

    def __init__(self, camera: PinholeCamera, background_temperature: float = 290.0, netd: float = 0.05,
                 encoding: str = "16UC1", kelvin_per_count: float = 0.04, band_um=(7.5, 14.0),
                 emissivity: float = 1.0):
        if encoding not in ("16UC1", "32FC1"):
            raise ValueError(f"encoding must be 16UC1 or 32FC1, got {encoding!r}")
        self.camera = camera
        self.background_temperature = float(background_temperature)
        self.netd = float(netd)
        self.encoding = encoding
        self.kelvin_per_count = float(kelvin_per_count)
        self.emissivity = float(emissivity)
        self.band = band_model(band_um)
        self.background_radiance = float(self.band.radiance(self.background_temperature))
        self._tables: dict[tuple, np.ndarray] = {}  # _background_table's, made on first use

    @classmethod
    def from_scene(cls, camera) -> "ThermalRenderer":
        """From a scene's camera (``observation.scene_camera.Camera``)."""
        s = camera.sensor
        return cls(PinholeCamera.from_scene(camera), camera.background_temperature, s.netd, s.encoding,
                   s.kelvin_per_count, s.band_um, camera.bomb_temperature.emissivity)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.camera.height, self.camera.width)

    def discs(self, positions, diameters) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel centres (N, 2), radii (N,) and depths (N,) of the bombs' discs."""
        positions = np.asarray(positions, float).reshape(-1, 3)
        uv, depth = self.camera.project(positions)
        radius = self.camera.apparent_radius(0.5 * np.asarray(diameters, float), positions)
        radius = np.where(depth > 0, radius, np.nan)
        return uv, radius, depth

    def _composited(self, positions, diameters, temperatures) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """The discs composited (``_composite``): the slot image, the touched pixels' radiances and flat
        indices, and their count."""
        uv, radius, depth = self.discs(positions, diameters)
        slot = np.zeros(self.shape, dtype=np.int32)
        L = np.empty(slot.size)
        where = np.empty(slot.size, dtype=np.int64)
        n = 0
        if len(depth):
            Lb = (self.emissivity * self.band.radiance(np.broadcast_to(temperatures, depth.shape))
                  + (1.0 - self.emissivity) * self.background_radiance)
            order = np.argsort(-np.where(depth > 0, depth, -np.inf), kind="stable")  # far to near
            order = order[depth[order] > 0]
            n = _composite(slot, L, where, np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1]),
                           np.ascontiguousarray(radius), np.ascontiguousarray(Lb, dtype=float),
                           self.background_radiance, order)
        return slot, L, where, n

    def radiance_image(self, positions, diameters, temperatures) -> tuple[np.ndarray, np.ndarray]:
        """In-band radiance image (H, W) float64 and the mask of pixels any bomb touched."""
        slot, L, where, n = self._composited(positions, diameters, temperatures)
        full = np.full(self.shape, self.background_radiance)
        full.ravel()[where[:n]] = L[:n]
        return full, (slot > 0).astype(np.uint8)

    def temperature_image(self, positions, diameters, temperatures,
                          rng: np.random.Generator | None = None) -> np.ndarray:
        """Brightness temperature (H, W) float32 (K); with ``rng``, NETD noise added."""
        return self._job(positions, diameters, temperatures, rng, counts=False)()

    def _background_table(self, noisy: bool, counts: bool) -> np.ndarray:
        """What an untouched pixel reports, per value of its noise bits (one value without noise)."""
        key = (noisy, counts, self.background_temperature, self.netd, self.kelvin_per_count)  # (if one is changed)
        if key not in self._tables:
            table = np.empty(65536 if noisy else 1, np.uint16 if counts else np.float32)
            _background_table(self.background_temperature, NORMAL_QUANTILES if noisy else NORMAL_QUANTILES[:0],
                              self.netd, self.kelvin_per_count, counts, table)
            self._tables[key] = table
        return self._tables[key]

    def _job(self, positions, diameters, temperatures, rng, counts: bool):
        noisy = rng is not None and self.netd > 0
        size = self.shape[0] * self.shape[1]
        noise = pixel_bits(noise_bits(rng, size), size) if noisy else np.zeros(0, np.uint16)
        table = self._background_table(noisy, counts)

        def finish() -> np.ndarray:
            _, L, where, n = self._composited(positions, diameters, temperatures)
            out = np.empty(self.shape, dtype=np.uint16 if counts else np.float32)
            _sensor(L, where, n, self.band.L, self.band.T, noise, NORMAL_QUANTILES, self.netd, self.kelvin_per_count,
                    table, counts, out)
            return out
        return finish

    def render_job(self, positions, diameters, temperatures, rng: np.random.Generator | None = None):
        """``render`` in two steps: the noise is drawn from ``rng`` now (frames stay reproducible in
        the order they are asked for), the returned function renders, on any thread: the compiled
        kernels release the GIL, so frames render in parallel (``render_in_order``)."""
        if self.encoding == "16UC1":  # fused: the same values as encode(temperature_image(...)) up to rounding
            return self._job(positions, diameters, temperatures, rng, counts=True)
        job = self._job(positions, diameters, temperatures, rng, counts=False)
        return lambda: encode(job(), self.encoding, self.kelvin_per_count)

    def render(self, positions, diameters, temperatures, rng: np.random.Generator | None = None) -> np.ndarray:
        """The encoded frame (uint16 counts for 16UC1, float32 K for 32FC1)."""
        return self.render_job(positions, diameters, temperatures, rng)()

    def to_temperature(self, image: np.ndarray) -> np.ndarray:
        return decode(image, self.encoding, self.kelvin_per_count)


def render_threads() -> int:
    """Threads that render frames: one per CPU this process may use."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def render_in_order(jobs: Iterable[tuple[T, Callable[[], np.ndarray]]], threads: int | None = None
                    ) -> Iterator[tuple[T, np.ndarray]]:
    """``(tag, job)`` -> ``(tag, job())`` in the same order, the jobs (``render_job``s) running on
    ``threads`` threads, at most that many ahead of the consumer."""
    threads = threads or render_threads()
    if threads == 1:
        yield from ((tag, job()) for tag, job in jobs)
        return
    with ThreadPoolExecutor(threads, thread_name_prefix="render") as pool:
        window: deque = deque()
        for tag, job in jobs:
            window.append((tag, pool.submit(job)))
            if len(window) > threads:
                tag, done = window.popleft()
                yield tag, done.result()
        while window:
            tag, done = window.popleft()
            yield tag, done.result()
