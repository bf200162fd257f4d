"""`ballistic-sim`: command-line entry points, each a few lines over the packages."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .config_files import DEFAULT_SCENE, resolve_scene_path


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the usage block is in --help)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _simulate(args: argparse.Namespace) -> None:
    from .io.tables import write_json, write_table
    from .physics.records import COLLISION_COLUMNS, DEPOSIT_COLUMNS
    from .physics.scene import dump_scene, load_scene
    from .physics.simulate import simulate

    scene = load_scene(resolve_scene_path(args.scene), args.set or ())
    out = Path(args.out)
    _writable_dir(out)
    collisions = False if args.no_collisions else None
    if args.engine == "python":
        result = simulate(scene, seed=args.seed, collisions=collisions, audit=args.audit)
    else:
        from .physics.compiled import simulate_compiled

        result = simulate_compiled(scene, seed=args.seed, collisions=collisions, broadphase=args.broadphase,
                                   audit=args.audit)
    write_table({k: result.deposits[k] for k in DEPOSIT_COLUMNS}, out / "deposits", args.format)
    write_table({k: result.collisions[k] for k in COLLISION_COLUMNS}, out / "collisions", args.format)
    summary = dict(result.summary, scene=scene.name, collisions_enabled=result.collisions_enabled)
    if result.audit is not None:
        summary["audit"] = result.audit
    write_json(summary, out / "summary.json")
    dump_scene(_resolved(scene, result), out / "scene.yaml")
    s = result.summary
    print(f"{scene.name}: {s['particles']} particles in {s['bursts']} bursts, {s['collisions']} collisions "
          f"({s['inter_burst_collisions']} inter-burst), p99 distance {s['distance_p99']:.1f} m, "
          f"{s['events']} events in {s['wall_time_s']:.3f} s -> {out}")


def _resolved(scene, result):
    """The scene exactly as run: the seed and collision switch actually used."""
    from dataclasses import replace

    return replace(scene, seed=result.seed,
                   collisions=replace(scene.collisions, enabled=result.collisions_enabled))


def _plot(args: argparse.Namespace) -> None:
    from .analysis.plots import plot_run

    for path in plot_run(Path(args.run_dir), Path(args.compare) if args.compare else None,
                         Path(args.out) if args.out else None):
        print(path)


def _writable_dir(path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise CliError(f"cannot create output folder {path}: {e.strerror}") from None
    if not path.is_dir():
        raise CliError(f"output path {path} is not a folder")


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="ballistic-sim",
        description="Volcanic ballistic bombs with in-flight collisions (Tsunematsu et al. 2014), "
                    "simulated exactly with discrete events.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser("simulate", help="run one eruption and write its deposits, collisions and summary")
    sim.add_argument("scene", nargs="?", default=str(DEFAULT_SCENE),
                     help="scene YAML (a path, or a name in config/ such as stromboli_fig3); "
                          "default: the paper's Table 2 scene")
    sim.add_argument("--seed", type=_seed, help="random seed (default: the scene's)")
    sim.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                     help="override one scene value, e.g. --set collisions.restitution=0.5 (repeatable)")
    sim.add_argument("--no-collisions", action="store_true", help="particles pass through each other")
    sim.add_argument("--out", required=True, help="output folder (created if missing)")
    sim.add_argument("--format", choices=("parquet", "csv"), default="parquet", help="table format")
    sim.add_argument("--engine", choices=("compiled", "python"), default="compiled",
                     help="compiled (numba; the first run on a machine compiles for ~40 s, then cached) or the "
                          "pure-Python reference engine; both give identical outputs")
    sim.add_argument("--broadphase", choices=("cells", "none"), default="none",
                     help="compiled engine's contact search: free-fall cell lists, or all pairs")
    sim.add_argument("--audit", action="store_true",
                     help="check invariants at every event and brute-force missed contacts (O(N^2): small scenes)")
    sim.set_defaults(run=_simulate)

    plot = sub.add_parser("plot", help="deposit map (paper Fig. 3 style) and distance histogram as PNG")
    plot.add_argument("run_dir", help="a folder written by `simulate`")
    plot.add_argument("--compare", metavar="RUN_DIR", help="a second run drawn beside it (e.g. collisions off)")
    plot.add_argument("--out", help="where to write the PNGs (default: run_dir)")
    plot.set_defaults(run=_plot)

    from .ensemble.cli import add_parsers as add_ensemble_parsers  # `ensemble` and `sweep`

    add_ensemble_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from .analysis.plots import PlotError
    from .io.tables import TableError
    from .physics.audit import AuditError
    from .physics.engine import EventStormError
    from .physics.scene import SceneError

    try:
        args.run(args)
    except (CliError, SceneError, PlotError, TableError, EventStormError, AuditError, FileNotFoundError) as e:
        message = str(e).strip().replace("\n", "; ")
        print(f"ballistic-sim {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ballistic-sim {args.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
