"""The same seed gives the same eruption on any x86-64 CPU, bit for bit: the draws, the masses and the
engines' records do not go through numpy's CPU-dispatched kernels, whose bits depend on the SIMD level
(numpy's AVX-512 ``power``, ``exp`` and ``log`` are not libm's, and an eruption is chaotic: one ulp of
one mass changes a dense plume's event count). Each run here is a fresh process, one with numpy's
dispatch above its baseline switched off (``NPY_DISABLE_CPU_FEATURES``) and OpenBLAS's kernels for its
oldest x86-64 core (``OPENBLAS_CORETYPE``), as on an older CPU. (The thermal view is not covered: its
band table and cooling use numpy's exp and a matmul, so a frame may differ in a rare pixel's count.)"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Table 2 at 20x its bombs per burst for the draws; a small dense plume (the engines' tests' own) for
# the reference engine's records, with and without drag.
DIGESTS = r"""
import hashlib, json
import numpy as np
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import apply_overrides, default_scene
from ballistic_sim.physics.simulate import simulate

def digest(arrays):
    h = hashlib.sha256()
    for name, a in arrays:
        h.update(name.encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()

table2 = default_scene()
big = sample(apply_overrides(table2, ["bursts.particles_per_burst.mean=2000"]), 1)
out = {"draws": digest([(k, getattr(big, k)) for k in ("burst_times", "burst", "position", "velocity",
                                                            "diameter", "density")] + [("mass", big.mass)])}
dense = ["bursts.last_burst_time=1", "vent.offset_sigma=1", "particles.diameter.mean=1.5",
         "collisions.restitution=0.5"]
for name, extra in (("vacuum", []), ("drag", ["air={}", "air.wind.profile=[[0, 2, 90], [300, 25, 200]]"])):
    r = simulate(apply_overrides(table2, dense + extra))
    out[name] = digest(sorted(r.deposits.items()) + sorted(r.collisions.items()))
    out[name + "_collisions"] = int(len(next(iter(r.collisions.values()))))
print(json.dumps(out))
"""


def dispatched_features() -> list[str]:
    """numpy's dispatch targets above its build's baseline that this CPU has."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def digests(env_extra: dict) -> dict:
    env = {**os.environ, **env_extra}
    out = subprocess.run([sys.executable, "-c", DIGESTS], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_same_eruption_with_numpys_simd_dispatch_switched_off():
    features = dispatched_features()
    if not features:
        pytest.skip("this CPU has nothing above numpy's baseline to switch off")
    here = digests({})
    older = digests({"NPY_DISABLE_CPU_FEATURES": " ".join(features), "OPENBLAS_CORETYPE": "Prescott"})
    assert here["vacuum_collisions"] > 50 and here["drag_collisions"] > 50  # scenes where collisions decide
    assert older == here, f"switched off: {features}"
