"""`ballistic-sim`: command-line entry points, each a few lines over the packages."""
from __future__ import annotations

import argparse
import signal
import sys
from contextlib import contextmanager
from pathlib import Path

from .argtypes import non_negative_int, rate_hz
from .config_files import DEFAULT_SCENE, resolve_scene_path
from .errors import CliError, UserError


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the usage block is in --help)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def _simulate(args: argparse.Namespace) -> None:
    from .io.outputs import Outputs
    from .io.tables import write_json, write_table
    from .physics.records import COLLISION_COLUMNS
    from .physics.scene import as_run, load_scene, scene_yaml
    from .physics.simulate import simulate

    scene_path = resolve_scene_path(args.scene)
    scene = load_scene(scene_path, args.set or ())
    if not (args.out or args.mcap or args.rrd):
        raise CliError("nothing to write: give --out DIR, --mcap FILE and/or --rrd FILE")
    collisions = False if args.no_collisions else None
    report = []
    with Outputs(inputs=[scene_path]) as outs:  # every output claimed before the run, committed after it
        run = outs.folder(args.out, "--out", "ballistic-sim simulate") if args.out else None
        tables = {name: run.file(f"{name}.{args.format}") for name in ("deposits", "collisions")} if run else {}
        files = {name: run.file(name) for name in ("summary.json", "scene.yaml")} if run else {}
        mcap = outs.file(args.mcap, "--mcap") if args.mcap else None
        rrd = outs.file(args.rrd, "--rrd") if args.rrd else None
        if mcap or rrd:
            report += _record(scene, args, outs, mcap, rrd)
        if run is not None:
            if args.engine == "python":
                result = simulate(scene, seed=args.seed, collisions=collisions, audit=args.audit)
            else:
                from .physics.compiled import simulate_compiled

                result = simulate_compiled(scene, seed=args.seed, collisions=collisions,
                                           broadphase=args.broadphase, audit=args.audit)
            write_table(result.deposits, tables["deposits"], args.format)  # the ground may add columns
            write_table({k: result.collisions[k] for k in COLLISION_COLUMNS}, tables["collisions"], args.format)
            summary = dict(result.summary, scene=scene.name, collisions_enabled=result.collisions_enabled,
                           engine=args.engine)
            summary.setdefault("broadphase", "none")  # the reference engine tests all pairs
            if result.audit is not None:
                summary["audit"] = result.audit
            write_json(summary, files["summary.json"])
            files["scene.yaml"].write_text(scene_yaml(as_run(scene, result.seed, result.collisions_enabled)))
            s = result.summary
            load = f" (+ {s['load_time_s']:.3f} s loading the compiled engine)" if s["load_time_s"] else ""
            report.append(f"{scene.name}: {s['particles']} particles in {s['bursts']} bursts, {s['collisions']} "
                          f"collisions ({s['inter_burst_collisions']} inter-burst), p99 distance "
                          f"{s['distance_p99']:.1f} m, {s['events']} events in {s['wall_time_s']:.3f} s{load} "
                          f"-> {run.path}")
    print("\n".join(report))  # once everything is in place


def _record(scene, args: argparse.Namespace, outs, mcap, rrd) -> list[str]:
    """The eruption node's messages, written to MCAP without DDS (and converted to Rerun); what to report."""
    from .recording.offline import record_offline
    from .ros.stream import StreamConfig

    seed = scene.seed if args.seed is None else args.seed
    config = StreamConfig(scene=scene, seed=seed, collisions=not args.no_collisions and scene.collisions.enabled,
                          state_rate=args.state_rate, marker_rate=min(args.marker_rate, args.state_rate),
                          engine=args.engine, events=args.events)
    recording = mcap or outs.scratch(rrd, ".mcap")  # --rrd alone: the MCAP is a temporary, always removed
    result = record_offline(config, recording, args.compression)
    s, report = result.stats, []
    if mcap:
        report.append(f"{s.messages} messages ({s.bytes / 1e6:.1f} MB serialised, "
                      f"{mcap.path.stat().st_size / 1e6:.1f} MB on disk) in {result.wall_time_s:.2f} s -> {args.mcap}")
    if rrd:
        from .recording.rerun_export import export_rrd

        export_rrd(recording, rrd)
        report.append(f"rerun recording -> {args.rrd}")
    return report


def _plot(args: argparse.Namespace) -> None:
    from .analysis.plots import plot_run
    from .errors import warn

    for path in plot_run(Path(args.run_dir), Path(args.compare) if args.compare else None,
                         Path(args.out) if args.out else None, allow_damaged=args.allow_damaged,
                         warn=lambda text: warn("plot", text)):
        print(path)


def build_parser() -> argparse.ArgumentParser:
    from .recording import COMPRESSIONS, EVENTS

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
    sim.add_argument("--seed", type=non_negative_int, help="random seed (default: the scene's)")
    sim.add_argument("--set", action="append", metavar="KEY.PATH=VALUE",
                     help="override one scene value, e.g. --set collisions.restitution=0.5 (repeatable)")
    sim.add_argument("--no-collisions", action="store_true", help="particles pass through each other")
    sim.add_argument("--out", help="output folder for the tables and summary (created if missing)")
    sim.add_argument("--mcap", metavar="FILE.mcap",
                     help="also write the eruption node's messages to a rosbag2-compatible MCAP (no DDS)")
    sim.add_argument("--rrd", metavar="FILE.rrd", help="also write a Rerun recording of the eruption")
    sim.add_argument("--compression", choices=COMPRESSIONS, default="zstd", help="MCAP chunk compression")
    sim.add_argument("--state-rate", type=rate_hz, default=50.0, metavar="HZ",
                     help="sim-time rate of particle states in the MCAP (the node's state_rate)")
    sim.add_argument("--marker-rate", type=rate_hz, default=10.0, metavar="HZ",
                     help="sim-time rate of markers in the MCAP (the node's marker_rate)")
    sim.add_argument("--events", choices=EVENTS, default="each",
                     help="collisions and deposits in the MCAP: one message each, or batched: one message per "
                          "state tick on /eruption/collision_batches and /eruption/deposit_batches (the node's events)")
    sim.add_argument("--format", choices=("parquet", "csv"), default="parquet", help="table format")
    sim.add_argument("--engine", choices=("compiled", "python"), default="compiled",
                     help="compiled (numba; the first run on a machine compiles for ~20 s, then cached) or the "
                          "pure-Python reference engine; both give identical outputs")
    sim.add_argument("--broadphase", choices=("auto", "cells", "none"), default="auto",
                     help="compiled engine's contact search: free-fall cell lists, all pairs, or auto (cells "
                          "when over 12,000 bombs would be in the air at once); identical outputs")
    sim.add_argument("--audit", action="store_true",
                     help="check invariants at every event and brute-force missed contacts (O(N^2): small scenes)")
    sim.set_defaults(run=_simulate)

    plot = sub.add_parser("plot", help="deposit map (paper Fig. 3 style) and distance histogram as PNG")
    plot.add_argument("run_dir", help="a folder written by `simulate`")
    plot.add_argument("--compare", metavar="RUN_DIR", help="a second run drawn beside it (e.g. collisions off)")
    plot.add_argument("--out", help="where to write the PNGs (default: run_dir)")
    plot.add_argument("--allow-damaged", action="store_true",
                      help="plot a run folder whose files do not match its manifest (a failed or altered run), "
                           "with a warning, instead of refusing it")
    plot.set_defaults(run=_plot)

    from .ensemble.cli import add_parsers as add_ensemble_parsers  # `ensemble` and `sweep`
    from .recording.commands import add_commands as add_recording_parsers  # `info`, `replay`, `rerun`
    from .observation.commands import add_commands as add_observation_parsers  # `import-observation`, `track`, `compare`

    add_ensemble_parsers(sub)
    add_recording_parsers(sub)
    add_observation_parsers(sub)
    from .serve import add_command as add_serve_parser  # `serve`: live to Foxglove over WebSocket

    add_serve_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt:  # Ctrl-C while the commands load
        print("ballistic-sim: interrupted", file=sys.stderr)
        return 130
    try:
        if getattr(args, "stops_cleanly", False):  # a command with its own StopRequest (replay): a signal is its stop
            args.run(args)
        else:
            with _terminate_as_interrupt():
                args.run(args)
    except (UserError, FileNotFoundError) as e:
        message = str(e).strip().replace("\n", "; ")
        print(f"ballistic-sim {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ballistic-sim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `... | head`: the reader has gone; stop quietly, as Unix tools do
        _silence_stdout()
        return 141  # 128 + SIGPIPE, what a shell reports for a tool its pipe closed
    return 0


@contextmanager
def _terminate_as_interrupt():
    """SIGTERM unwinds like Ctrl-C (outputs discarded, temporaries removed) instead of killing outright;
    both go through ``io.outputs.interrupt``, which also stops the outputs' commit if Python dropped the
    KeyboardInterrupt (raised inside a C callback, as during numba's compilation)."""
    from .io.outputs import forget_signals, interrupt

    def unraisable(info):  # the dropped KeyboardInterrupt is handled (commit refuses): no traceback for it
        if not issubclass(info.exc_type, KeyboardInterrupt):
            default_hook(info)

    forget_signals()
    try:
        previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread: signals stay as they are
        previous = {}
    default_hook, sys.unraisablehook = sys.unraisablehook, unraisable
    try:
        yield
    finally:
        sys.unraisablehook = default_hook
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's last flush does not fail again."""
    import os

    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # stdout without a file descriptor (tests): nothing to flush there
        pass


if __name__ == "__main__":
    # `python -m ballistic_sim.cli`: run the package's own module, not this __main__ copy, so that the
    # error classes the subcommands import (CliError, ...) are the ones main() catches
    from ballistic_sim.cli import main as package_main

    sys.exit(package_main())
