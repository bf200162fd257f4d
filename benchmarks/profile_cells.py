"""Where the cells mode spends its time: cycle counters around the event loop's handlers.

Copies this checkout's ``ballistic_sim`` and ``config`` to a temporary folder, inserts
``llvm.readcyclecounter`` reads around the heap pop, the crossing handler (relink, the new layer's
gather and pair tests, scheduling the next crossing), the collision handler and the frame rebuild,
and runs the scenes there (its own numba cache; the first run compiles). The checkout itself is not
touched. Counters are TSC cycles (constant rate), with their own overhead of a few tens of cycles each.

    .venv/bin/python benchmarks/profile_cells.py 20x100 200x100 2000x10

A scene ``PxB`` is Table 2 with P bombs per burst and B bursts (as in cells_scaling.py).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CYCLES = '''
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic


@intrinsic
def cycles(typingctx):
    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", [], ir.FunctionType(ir.IntType(64), []))
        return builder.call(fn, [])

    return types.int64(), codegen


'''
# (file, old, new): each old text must occur in the source, or the profile refuses to run
PATCHES = [
    ("kernels.py", "JIT = dict(", CYCLES + "JIT = dict("),
    ("loop.py", "from .kernels import FLAT, INLINE", "from .kernels import FLAT, INLINE, cycles"),
    ("loop.py", "def run(S):", "def run(S, prof):"),
    ("loop.py", "        t, kind, a, b, va, vb, t_ref, tau = pop(S.h, S.hk, qsize)\n",
     "        c0 = cycles()\n        t, kind, a, b, va, vb, t_ref, tau = pop(S.h, S.hk, qsize)\n"
     "        prof[0] += cycles() - c0\n        prof[9] += 1\n"),
    ("loop.py", "            on_crossing(S, a, b, t)\n",
     "            c0 = cycles()\n            on_crossing(S, a, b, t, prof)\n            prof[1] += cycles() - c0\n"),
    ("loop.py", "            on_collision(S, a, b, r)\n",
     "            c0 = cycles()\n            on_collision(S, a, b, r)\n            prof[2] += cycles() - c0\n"),
    ("loop.py", "                rebuild(S, t)\n",
     "                c0 = cycles()\n                rebuild(S, t)\n                prof[3] += cycles() - c0\n"),
    ("handlers.py", "from .kernels import FLAT, HOT, dot3, respond", "from .kernels import FLAT, HOT, cycles, dot3, respond"),
    ("handlers.py", "def on_crossing(S, i, code, t):", "def on_crossing(S, i, code, t, prof):"),
    ("handlers.py", "    cross(S, i, axis, direction)\n    test_new_layer(S, i, axis, direction, t)\n"
     "    schedule_crossing(S, i, t)",
     "    c0 = cycles()\n    cross(S, i, axis, direction)\n"
     "    c1 = cycles()\n    test_new_layer(S, i, axis, direction, t, prof)\n"
     "    c2 = cycles()\n    schedule_crossing(S, i, t)\n"
     "    prof[4] += c1 - c0\n    prof[5] += c2 - c1\n    prof[6] += cycles() - c2"),
    ("broadphase.py", "from .kernels import FLAT, HOT\n", "from .kernels import FLAT, HOT, cycles\n"),
    ("broadphase.py", "def test_new_layer(S, c, axis, direction, now):", "def test_new_layer(S, c, axis, direction, now, prof):"),
    ("broadphase.py", "    test_candidates(S, c, gather_new_layer(S, c, axis, direction), now)",
     "    c0 = cycles()\n    n = gather_new_layer(S, c, axis, direction)\n"
     "    c1 = cycles()\n    test_candidates(S, c, n, now)\n"
     "    prof[7] += c1 - c0\n    prof[8] += cycles() - c1"),
    ("engine.py", "status, t_storm = run(S)", "status, t_storm = run(S, PROF)"),
    ("engine.py", "HEAP_ROWS = 4", "PROF = np.zeros(16, dtype=np.int64)\nHEAP_ROWS = 4"),
]
NAMES = ["pop", "crossing", "collision", "rebuild", "crossing: relink", "crossing: new layer",
         "crossing: next crossing", "new layer: gather", "new layer: pair tests"]

WORKER = '''
import sys, time
from pathlib import Path
import ballistic_sim.physics.compiled.engine as E
from ballistic_sim.physics.engine import EngineConfig
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import load_scene
NAMES = {names!r}
def scene(p, b):
    return load_scene(Path("config/stromboli_table2.yaml"),
                      [f"bursts.particles_per_burst.mean={{p}}", f"bursts.last_burst_time={{b * 0.1!r}}"])
tiny = scene(5, 3)
E.CompiledEngine(sample(tiny, 1), EngineConfig.from_scene(tiny), "cells").run()
for spec in sys.argv[1:]:
    p, b = map(int, spec.split("x"))
    sc = scene(p, b)
    E.PROF[:] = 0
    e = E.CompiledEngine(sample(sc, 1), EngineConfig.from_scene(sc), "cells")
    start = time.perf_counter(); e.run(); wall = time.perf_counter() - start
    c = e.counters
    print(f"{{spec}}: {{e.processed}} events, {{wall:.2f}} s ({{1e6 * wall / e.processed:.1f}} us/event), "
          f"{{c['crossings'] / e.processed:.1f}} crossings and {{c['pair_tests'] / e.processed:.0f}} pair tests "
          f"per event, {{E.PROF[9]}} pops")
    for k, name in enumerate(NAMES):
        per = "pop" if k == 0 else "crossing" if k in (1, 4, 5, 6, 7, 8) else "event"
        count = E.PROF[9] if k == 0 else c["crossings"] if per == "crossing" else e.processed
        print(f"  {{name:24s}} {{E.PROF[k] / e.processed:9.0f}} cycles/event  {{E.PROF[k] / max(count, 1):7.0f}} per {{per}}")
'''


def run_patched(tool: str, patches, code: str, args=()) -> int:
    """Run ``code`` in a fresh process over a copy of this checkout's ``ballistic_sim`` and ``config`` with
    ``patches`` applied to ``physics/compiled`` (its own numba cache; the checkout is not touched)."""
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for folder in ("ballistic_sim", "config"):
            shutil.copytree(ROOT / folder, work / folder, ignore=shutil.ignore_patterns("__pycache__"))
        compiled = work / "ballistic_sim" / "physics" / "compiled"
        for name, old, new in patches:
            path = compiled / name
            text = path.read_text()
            if old not in text:
                sys.exit(f"{tool}: {name} has changed ({old.strip().splitlines()[0]!r} not found); update PATCHES")
            path.write_text(text.replace(old, new, 1))
        return subprocess.run([sys.executable, "-c", code, *args], cwd=work,
                              env=dict(os.environ, PYTHONPATH=str(work))).returncode


def main() -> int:
    scenes = sys.argv[1:] or ["20x100", "200x100", "2000x10"]
    return run_patched("profile_cells", PATCHES, WORKER.format(names=NAMES), scenes)


if __name__ == "__main__":
    sys.exit(main())
