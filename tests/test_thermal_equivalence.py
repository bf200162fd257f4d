"""The thermal renderer against its previous implementation (tests/thermal_reference.py: a filled
float64 radiance image and one pass over every pixel), byte for byte: rendered scenes, random discs
through the renderer (both encodings, with and without noise, clipped counts, images whose pixel count
is not a multiple of 4), and the compositing kernel on discs placed on pixel edges and centres."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ballistic_sim.observation import thermal
from ballistic_sim.observation.camera import PinholeCamera
from ballistic_sim.observation.camera_info import CameraInfo
from ballistic_sim.observation.thermal import ThermalRenderer
from ballistic_sim.physics.scene import apply_overrides, load_scene
from thermal_reference import _composite as reference_composite
from thermal_reference import reference_radiance, reference_render

CONFIG = Path(__file__).resolve().parents[1] / "config"


def same_frames(renderer, positions, diameters, temperatures, seed=None):
    rngs = (None, None) if seed is None else (np.random.default_rng(seed), np.random.default_rng(seed))
    new = renderer.render(positions, diameters, temperatures, rngs[0])
    old = reference_render(renderer, positions, diameters, temperatures, rngs[1])
    assert new.dtype == old.dtype and new.shape == old.shape
    assert new.tobytes() == old.tobytes()
    if rngs[0] is not None:  # both drew the same words: the generators go on alike
        assert rngs[0].bit_generator.state == rngs[1].bit_generator.state
    L, touched = renderer.radiance_image(positions, diameters, temperatures)
    L_old, touched_old = reference_radiance(renderer, positions, diameters, temperatures)
    assert L.tobytes() == L_old.tobytes() and np.array_equal(touched, touched_old)
    return new


def test_table2_frames_are_the_previous_renderers():
    from ballistic_sim.observation.frames import SimulatedObservation

    scene = apply_overrides(load_scene(CONFIG / "stromboli_thermal.yaml"), ["bursts.last_burst_time=2.0"])
    obs = SimulatedObservation(scene)
    for k, t in enumerate(obs.frame_times(0.5, 6.0)[::12]):
        truth = obs.truth(float(t))
        frame = same_frames(obs.renderer, truth.position, obs.initial.diameter[truth.ids], truth.temperature, seed=k)
        assert (frame > 7400).sum() > 0 or len(truth.ids) == 0  # hot pixels among the noise


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("encoding, netd, kelvin_per_count", [
    ("16UC1", 0.05, 0.04), ("16UC1", 0.0, 0.04), ("16UC1", 2.0, 0.01), ("16UC1", 0.05, 0.004),  # clipped at 65535
    ("32FC1", 0.05, 0.04), ("32FC1", 0.0, 0.04)])
def test_random_discs_render_the_previous_frames(seed, encoding, netd, kelvin_per_count):
    rng = np.random.default_rng(seed)
    width, height = [(64, 48), (37, 29), (101, 3)][seed % 3]  # 37 x 29, 101 x 3: not a multiple of 4 pixels
    info = CameraInfo.ideal(width, height, 30.0)
    cam = PinholeCamera.from_look_at((0.0, -100.0, 0.0), (0.0, 0.0, 0.0), info)
    renderer = ThermalRenderer(cam, background_temperature=rng.uniform(200.0, 320.0), netd=netd, encoding=encoding,
                               kelvin_per_count=kelvin_per_count, emissivity=rng.uniform(0.6, 1.0))
    n = int(rng.integers(0, 300))
    positions = np.column_stack([rng.uniform(-40, 40, n), rng.uniform(-150, 100, n), rng.uniform(-30, 30, n)])
    diameters = np.exp(rng.uniform(np.log(0.05), np.log(20.0), n))  # sub-pixel to tens of pixels
    temperatures = rng.uniform(20.0, 5000.0, n)  # beyond the band table at both ends
    if n > 4:
        positions[:2, 1] = -100.0  # in the camera's plane: not in front
        positions[2] = positions[3]  # two bombs at the same depth, painter's order by list order
    same_frames(renderer, positions, diameters, temperatures, seed=seed if netd > 0 else None)
    same_frames(renderer, positions, diameters, temperatures)  # no noise
    same_frames(renderer, np.zeros((0, 3)), [], [], seed=seed)  # the background alone


@pytest.mark.parametrize("seed", range(20))
def test_composite_on_pixel_edges_and_centres(seed):
    """Disc centres on pixel edges and centres (the y edges exactly +-0 and shared by rows), radii of
    whole and half pixels, overlapping discs, partly or wholly outside the image."""
    rng = np.random.default_rng(100 + seed)
    H, W = 23, 31
    n = 60
    u = rng.integers(-4, W + 4, n) + rng.choice([0.0, 0.5, -0.5, 0.25, 1e-12, rng.uniform()], n)
    v = rng.integers(-4, H + 4, n) + rng.choice([0.0, 0.5, -0.5, 0.25, 1e-12, rng.uniform()], n)
    r = rng.choice([0.5, 1.0, 1.5, 2.0, 3.5, 0.1, rng.uniform(0, 6), 40.0], n)
    r[:3] = [0.0, -1.0, np.nan]  # skipped
    u[3] = np.nan
    Lb = rng.uniform(0.0, 100.0, n)
    order = rng.permutation(n)
    L_bg = 3.25
    L_old = np.full((H, W), L_bg)
    touched_old = np.zeros((H, W), np.uint8)
    reference_composite(L_old, touched_old, u, v, r, Lb, order)
    slot = np.zeros((H, W), np.int32)
    L = np.empty(H * W)
    where = np.empty(H * W, np.int64)
    count = thermal._composite(slot, L, where, u, v, r, Lb, L_bg, order)
    assert np.array_equal(slot > 0, touched_old > 0)
    assert sorted(where[:count]) == list(np.flatnonzero(touched_old))
    assert np.array_equal(slot.ravel()[where[:count]], np.arange(1, count + 1))
    assert L[:count].tobytes() == L_old.ravel()[where[:count]].tobytes()


def test_pixel_bits_are_the_words_quarters():
    words = np.random.default_rng(1).bit_generator.random_raw(7)
    i = np.arange(27)
    expected = (words[i // 4] >> (16 * (i % 4)).astype(np.uint64)) & np.uint64(0xFFFF)
    assert np.array_equal(thermal.pixel_bits(words, 27), expected)
    assert np.array_equal(thermal.pixel_bits(words.astype(">u8"), 27), expected)


def test_lower_bound_is_searchsorted():
    L = thermal.band_model((7.5, 14.0)).L
    x = np.concatenate([L, np.nextafter(L, 0.0), np.nextafter(L, np.inf), [np.inf, -np.inf, np.nan, 0.0, -0.0, -1.0],
                        np.random.default_rng(2).uniform(0, 2 * L[-1], 99)])
    longer = np.concatenate([L, L[-1] + np.arange(1, 9000)])  # more halvings than a band table takes
    for a in (L, L[:1], L[:2], L[:7], longer):
        assert [thermal._lower_bound(a, v) for v in x] == list(np.searchsorted(a, x))
