"""Ablation of issue 18's prefetches (branch mlp): patched copies of this checkout, and main at 1a29ba2,
run interleaved through cells_scaling.run_one (fresh process per run, CPU s, medians).

    .venv/bin/python benchmarks/results/mlp_variants.py main,all,no_gather 2000x100 2
    .venv/bin/python benchmarks/results/mlp_variants.py main,all,no_gather,no_pop 20x100 7 5   # repeat 7, inner 5
"""
import shutil, statistics, sys, tempfile
from pathlib import Path
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import cells_scaling as C
C_DIR = "ballistic_sim/physics/compiled/"
VARIANTS = {
    "main": None,
    "all": [],
    "no_pop": [("queue.py", "        prefetch_row(h, s1, 0)\n        prefetch_row(h, s1, WIDTH - 1)\n", "")],
    "no_gather": [("cells.py", "    _prefetch_chains(lo0, hi0, lo1, hi1, lo2, hi2, I, head, mask)\n", "")],
    "heads_only": [("cells.py", "CHAIN_PREFETCH = 2", "CHAIN_PREFETCH = 0")],
    "no_cand": [("broadphase.py", "PIPELINE = 6", "PIPELINE = 0"),
                ("broadphase.py", "        prefetch_candidate(F, I, cand[k])\n", "        pass\n"),
                ("broadphase.py", "            prefetch_candidate(F, I, cand[k + PIPELINE])\n", "            pass\n")],
    "chain1": [("cells.py", "CHAIN_PREFETCH = 2", "CHAIN_PREFETCH = 1")],
    "chain3_pipe10": [("cells.py", "CHAIN_PREFETCH = 2", "CHAIN_PREFETCH = 3"), ("broadphase.py", "PIPELINE = 6", "PIPELINE = 10")],
}
pick = sys.argv[1].split(",")
scenes = sys.argv[2].split(",")
repeat = int(sys.argv[3])
inner = int(sys.argv[4]) if len(sys.argv) > 4 else 1  # runs per process, its fastest (short scenes)
with tempfile.TemporaryDirectory() as tmp:
    srcs = {}
    for name in pick:
        d = Path(tmp) / name
        d.mkdir()
        if VARIANTS[name] is None:
            C.export("1a29ba2", d)
        else:
            for f in ("ballistic_sim", "config"):
                shutil.copytree(ROOT / f, d / f, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
            for fn, old, new in VARIANTS[name]:
                p = d / C_DIR / fn
                s = p.read_text()
                assert old in s, (name, old)
                p.write_text(s.replace(old, new))
        srcs[name] = d
    for spec in scenes:
        p, b = map(int, spec.split("x"))
        runs = {n: [] for n in srcs}
        for _ in range(repeat):
            for n, d in srcs.items():
                r = C.run_one(d, p, b, "cells", 3600, inner)
                runs[n].append(r)
                print(f"  {spec} {n:14s} cpu {r['cpu_s']:.3f} wall {r['wall_s']:.3f} crossings {r['counters']['crossings']} tests {r['counters']['pair_tests']} events {r['events']}", flush=True)
        base = statistics.median(r["cpu_s"] for r in runs[pick[0]])
        for n, rs in runs.items():
            cpu = statistics.median(r["cpu_s"] for r in rs)
            print(f"{spec} {n:14s} median cpu {cpu:.3f} s  ratio vs {pick[0]} {cpu / base:.3f}  runs {[round(r['cpu_s'], 3) for r in rs]}", flush=True)
