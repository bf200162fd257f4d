"""Regenerates the committed ensemble and sweep figures (docs/sweep/, docs/ensemble/): the paper's
Figs 5-9 as `ballistic-sim sweep` runs, and a Table 2 hazard map as `ballistic-sim ensemble`.

    make figures-sweep          # = .venv/bin/python docs/make_sweep_figures.py
    python docs/make_sweep_figures.py --runs 100 --workers 2

Every sweep: the Table 2 scene, root seed 1, the same seeds for every value, collisions on and off
from the same draws. Fig. 7 fixes the diameter (sigma 0) so that the x axis is the bombs' diameter.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

from ballistic_sim.cli import main

DOCS = Path(__file__).resolve().parent
SWEEPS = [  # (figure, --param, extra arguments)
    ("Fig. 5", "N=250,500,1000,2000,4000,8000", ["--logx"]),
    ("Fig. 6 and Fig. 9", "interval=0.1,0.2,0.5,1,2,5,10,20", ["--logx"]),
    ("Fig. 7", "diameter=0.1,0.25,0.5,1,1.5,2,3", ["--set", "particles.diameter.sigma=0"]),
    ("Fig. 8", "C_R=0,0.2,0.4,0.6,0.8,1", []),
]


def run(argv: list[str]) -> None:
    print("ballistic-sim", " ".join(argv), flush=True)
    rc = main(argv)
    if rc:
        sys.exit(rc)


def findings(folder: Path) -> dict:
    """The numbers the README compares with the paper, from the sweep JSON and the Fig. 9 points."""
    import numpy as np

    def rows(slug):
        return {r["value"]: r for r in json.loads((folder / f"sweep_{slug}.json").read_text())["rows"]}

    def fit(x, y):
        k, c = np.polyfit(x, y, 1)
        r2 = 1 - np.sum((y - (k * x + c)) ** 2) / np.sum((y - np.mean(y)) ** 2)
        return {"slope_m_per_unit": float(k), "intercept_m": float(c), "r2": float(r2)}

    out = {}
    for slug in ("total_particles", "burst_interval", "diameter", "restitution"):
        r = rows(slug)
        out[slug] = {str(v): {"p50_on": row["collisions_p50"], "p90_on": row["collisions_p90"],
                              "p99_on": row["collisions_p99"], "p99_off": row["no_collisions_p99"],
                              "p99_ratio": row["collisions_p99"] / row["no_collisions_p99"],
                              "max_on": row["collisions_max"], "max_off": row["no_collisions_max"],
                              "collisions_per_eruption": row["collisions_per_eruption"],
                              "inter_burst_per_eruption": row["inter_burst_per_eruption"],
                              "intra_burst_per_eruption": row["intra_burst_per_eruption"],
                              "fraction_collided": row["fraction_collided"],
                              "collisions_per_bomb": row["collisions_per_bomb"]} for v, row in r.items()}
    c = rows("restitution")
    x = np.array(sorted(c))
    out["restitution_p99_linear_fit"] = fit(x, np.array([c[v]["collisions_p99"] for v in x]))
    out["restitution_p90_linear_fit"] = fit(x, np.array([c[v]["collisions_p90"] for v in x]))
    z = np.load(folder / "scatter_burst_interval.npz")
    d, n, m = z["distance"].astype(float), z["n_collisions"], z["mass"].astype(float)
    far = d > 500
    k = int(np.argmax(d))
    out["fig9"] = {
        "runs": int(len(np.unique(z["run"]))), "bombs": int(len(d)),
        "farthest": {"distance_m": float(d[k]), "mass_kg": float(m[k]), "collisions": int(n[k])},
        "max_collisions": int(n.max()),
        "max_distance_by_collisions_m": {str(i): float(d[n == i].max()) for i in range(int(n.max()) + 1)
                                         if (n == i).any()},
        "median_distance_by_collisions_m": {str(i): float(np.median(d[n == i])) for i in range(int(n.max()) + 1)
                                            if (n == i).any()},
        "beyond_500m": int(far.sum()),
        "beyond_500m_with_under_6_collisions": float(np.mean(n[far] < 6)) if far.any() else None,
        "beyond_500m_lighter_than_50kg": float(np.mean(m[far] < 50)) if far.any() else None,
        "heavier_than_500kg": int((m > 500).sum()),
        "heavier_than_500kg_within_100m": float(np.mean(d[m > 500] <= 100)) if (m > 500).any() else None,
        "over_10_collisions_max_distance_m": float(d[n > 10].max()) if (n > 10).any() else None,
        "distance_mass_spearman": float(np.corrcoef(np.argsort(np.argsort(d)), np.argsort(np.argsort(m)))[0, 1]),
    }
    return out


def main_script() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100, help="eruptions per swept value (default 100)")
    ap.add_argument("--ensemble-runs", type=int, default=1000, help="eruptions in the hazard map (default 1000)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=DOCS)
    a = ap.parse_args()
    common = ["--runs", str(a.runs), "--workers", str(a.workers), "--seed", "1", "--no-progress"]
    walls = {}
    start = time.perf_counter()
    for fig, param, extra in SWEEPS:
        t = time.perf_counter()
        run(["sweep", "--param", param, *common, *extra, "--out", str(a.out / "sweep")])
        walls[fig] = round(time.perf_counter() - t, 1)
    t = time.perf_counter()
    tmp = a.out / "ensemble"
    run(["ensemble", "--runs", str(a.ensemble_runs), "--workers", str(a.workers), "--seed", "1", "--no-progress",
         "--out", str(tmp)])
    (tmp / "hazard.nc").unlink()  # 7 MB: regenerated by the command, not committed
    walls["ensemble"] = round(time.perf_counter() - t, 1)
    walls["total"] = round(time.perf_counter() - start, 1)
    (a.out / "sweep" / "findings.json").write_text(json.dumps(findings(a.out / "sweep"), indent=2) + "\n")
    (a.out / "sweep" / "wall_times.json").write_text(json.dumps(
        {"command": " ".join(["python docs/make_sweep_figures.py"] + sys.argv[1:]), "runs": a.runs,
         "ensemble_runs": a.ensemble_runs, "workers": a.workers, "wall_s": walls}, indent=2) + "\n")
    print(walls)


if __name__ == "__main__":
    shutil.rmtree(DOCS / "sweep", ignore_errors=True) if "--out" not in sys.argv else None
    main_script()
