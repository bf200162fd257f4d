"""The drag integrator's cost and true error on Table 2's flights (collisions off), two source trees side by side.

Run: .venv/bin/python benchmarks/air_step_control.py [--base /tmp/stepctl_base] [--repeats 5] [--check 100]
Each tree is measured in its own subprocess (its own numba cache), alternately, ``--repeats`` times; the
table gives medians. Per tolerance (air.tolerance = 1e-3, the default, and 1e-2): knots (steps) and
right-hand-side evaluations per drag flight (``flight.fly_many`` over the seed's launch states), the wall
time of ``fly_many`` and of ``simulate_compiled`` with collisions off (and on, for comparison), and the
largest true position error / tolerance over ``--check`` flights (their dense output at 400 times and
their landing point against DOP853 at rtol 1e-12). The baseline tree: e.g. ``git worktree add --detach
/tmp/stepctl_base <commit>``; one without this script is run through this one.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOLERANCES = (1e-3, 1e-2)


def measure(check: int) -> dict:
    import time

    import numpy as np

    sys.path.insert(0, str(ROOT / "tests"))
    from ballistic_sim.physics.air import flight, flights
    from ballistic_sim.physics.air.model import build
    from ballistic_sim.physics.compiled import simulate_compiled
    from ballistic_sim.physics.sampling import sample
    from ballistic_sim.physics.scene import apply_overrides, load_scene

    out = {}
    base = load_scene(ROOT / "config" / "stromboli_table2.yaml")
    for tol in TOLERANCES:
        scene = apply_overrides(base, ["air={}", f"air.tolerance={tol}", "collisions.enabled=false"])
        m = build(scene.air, scene.gravity)
        init = sample(scene, scene.seed)
        args = (m, init.diameter, init.density, init.position, init.velocity, scene.ground.z, tol, 4096)
        flight.fly_many(*args)  # compile or load
        simulate_compiled(scene)
        simulate_compiled(scene, collisions=True)
        t = time.perf_counter()
        status, tau, lp, lv, bound, steps, evals = flight.fly_many(*args)
        t_fly = time.perf_counter() - t
        t = time.perf_counter()
        simulate_compiled(scene)
        t_sim = time.perf_counter() - t
        t = time.perf_counter()
        simulate_compiled(scene, collisions=True)
        t_coll = time.perf_counter() - t
        worst = 0.0
        if check:
            from air_reference import land
            for i in np.linspace(0, len(init) - 1, check).astype(int):
                f = flights.integrate(m, init.diameter[i], init.density[i], init.position[i], init.velocity[i],
                                      scene.ground.z, tol)
                t_ref, _, sol = land(m, init.diameter[i], init.density[i], init.position[i], init.velocity[i],
                                     scene.ground.z)
                ts = np.linspace(0.0, min(t_ref, f.landing_time), 400)
                got, _ = f.states(ts)
                err = np.max(np.linalg.norm(got - sol.sol(ts)[:3].T, axis=1))
                err = max(err, float(np.linalg.norm(f.landing[0] - sol.sol(t_ref)[:3])))
                worst = max(worst, err / tol)
        out[str(tol)] = {"steps": float(np.mean(steps)), "evals": float(np.mean(evals)), "fly_s": t_fly,
                         "simulate_s": t_sim, "collisions_s": t_coll, "worst_error_per_tol": worst,
                         "bad": int(np.sum(status != 0))}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="/tmp/stepctl_base", help="the baseline source tree")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--check", type=int, default=100, help="flights checked against DOP853 (first repeat)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(measure(args.check)))
        return
    runs = {"base": [], "new": []}
    for r in range(args.repeats):
        for name, tree in (("base", Path(args.base)), ("new", ROOT)):
            env = dict(os.environ, PYTHONPATH=str(tree))
            cmd = [sys.executable, str(tree / "benchmarks" / "air_step_control.py"), "--child",
                   "--check", str(args.check if r == 0 else 0)]
            if not (tree / "benchmarks" / "air_step_control.py").exists():
                cmd[1] = str(Path(__file__).resolve())
                env["AIR_STEP_ROOT"] = str(tree)
            runs[name].append(json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                                         text=True).stdout.splitlines()[-1]))
    print("| tolerance | tree | steps/flight | evals/flight | fly_many (s) | simulate_compiled (s) "
          "| with collisions (s) | worst error/tol |")
    print("|---|---|---|---|---|---|---|---|")
    for tol in map(str, TOLERANCES):
        for name in runs:
            rows = [r[tol] for r in runs[name]]
            med = {k: statistics.median(r[k] for r in rows) for k in ("fly_s", "simulate_s", "collisions_s")}
            print(f"| {tol} | {name} | {rows[0]['steps']:.2f} | {rows[0]['evals']:.1f} | {med['fly_s']:.4f} | "
                  f"{med['simulate_s']:.4f} | {med['collisions_s']:.3f} | {rows[0]['worst_error_per_tol']:.2f} |")


if __name__ == "__main__":
    if os.environ.get("AIR_STEP_ROOT"):
        ROOT = Path(os.environ["AIR_STEP_ROOT"])
    main()
