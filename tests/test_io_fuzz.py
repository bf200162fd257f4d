"""Damaged inputs and hostile output paths through every command that reads or writes files.

The invariant for every case: exit 0 with correct, complete output, or exit 2 with one line on stderr,
every input and every previous output byte for byte as it was, and no temporary left behind; never a
traceback, a hang or a silently partial result. Classes (each parametrised below):

- MCAP corruption: a bit flipped at seeded offsets in every chunk and in every other region of the file
  (hypothesis: anywhere), truncation at every record boundary (and one byte into each record), zeroed
  4 kB ranges, a bad last byte, magic only, empty, not MCAP; valid files with garbage message bytes or
  foreign types on our topics. Through info, replay (refused before any DDS), rerun, track and compare.
- Run folders through plot and info: a changed, missing or extra-stale file, a damaged manifest, a commit
  cut short; a folder without a manifest (by hand) still plots.
- Output paths that collide with inputs or each other: the same path, another spelling, a symlink, a hard
  link, the same output twice, a run folder file that is the input scene, an output inside an input
  folder.
- Full disk: /dev/full behind every kind of output (files, run-folder members, plots, reports, .rrd),
  and a real 96 kB tmpfs in a private mount namespace (skipped where `unshare` is not allowed).
- Failed and interrupted runs (a watchdog error, SIGINT, SIGTERM) over previous outputs.
"""
from __future__ import annotations

import hashlib
import os
import random
import signal
import stat
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ballistic_sim_msgs.msg")
# outside pytest a UserWarning is a second line on stderr (matplotlib's "No artists with labels..."): fail on it
pytestmark = pytest.mark.filterwarnings("error::UserWarning")

from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

from ballistic_sim.io.manifest import MANIFEST, check_folder  # noqa: E402
from ballistic_sim.recording.reader import Recording  # noqa: E402
from cli_run import assert_one_line_error, run_main  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SYN = ROOT / "recordings" / "synthetic_observation"
CLI = str(Path(sys.prefix) / "bin" / "ballistic-sim")
SMALL = ["--set", "bursts.last_burst_time=1", "--set", "bursts.particles_per_burst.mean=5"]  # 50 bombs
SMALL_MESSAGES = 1542  # what SMALL's eruption records (/clock at the state ticks: 672 of each)
PREVIOUS = b"the previous output, which a failed command must leave alone\n"
NO_FITS = ["--min-points", "100000"]  # compare without launch fits: the outputs are what is tested here


# -- fixtures: one small eruption and the imported synthetic observation ---------------------------------
@pytest.fixture(scope="module")
def files(tmp_path_factory):
    from ballistic_sim.cli import main

    base = tmp_path_factory.mktemp("fuzz")
    eruption, obs, tracks = base / "eruption.mcap", base / "obs.mcap", base / "tracks.mcap"
    assert main(["simulate", *map(str, SMALL), "--mcap", str(eruption)]) == 0
    assert main(["import-observation", str(SYN), "--out", str(obs)]) == 0
    assert main(["import-observation", "--tracks", str(SYN / "tracks.csv"), "--camera-info",
                 str(SYN / "camera_info.yaml"), "--out", str(tracks)]) == 0  # small: no frames
    return {"eruption": eruption, "obs": obs, "tracks": tracks}


def records(data: bytes) -> list[tuple[int, int]]:
    """(offset, opcode) of every top-level record, after the leading magic."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        opcode, length = struct.unpack_from("<BQ", data, pos)
        out.append((pos, opcode))
        pos += 9 + length
    return out


def snapshot(*folders) -> dict:
    """Every file (and symlink) under the folders, hidden ones included, with a hash of its bytes: a
    refused command must leave this exactly as it was (no new file, no temporary, nothing changed)."""
    out = {}
    for folder in folders:
        for p in sorted(Path(folder).rglob("*")):
            if p.is_symlink():
                out[p] = ("link", os.readlink(p))
            elif p.is_file():
                out[p] = hashlib.sha256(p.read_bytes()).hexdigest()
            else:
                out[p] = "folder"
    return out


def assert_refused(rc, err, before: dict, *folders, fragments=()):
    """Exit 2, one line, and nothing changed: inputs and previous outputs as they were, no temporaries."""
    assert_one_line_error(rc, err, *fragments)
    assert snapshot(*folders) == before, "a refused command changed files"


# -- MCAP corruption classes ------------------------------------------------------------------------------
def _flip(data: bytes, offset: int, bit: int = 0) -> bytes:
    d = bytearray(data)
    d[offset] ^= 1 << bit
    return bytes(d)


def corruptions(path: Path, kinds=("flip", "cut", "zero", "special"), every: int = 1) -> dict:
    """(``every``: truncate at every ``every``-th record boundary only, and one byte into every third.)"""
    """name -> damaged bytes, every class of the module docstring (seeded: the same cases every run)."""
    data = path.read_bytes()
    rng = random.Random(17)
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    offsets = records(data)
    cases = {}
    if "flip" in kinds:
        for k, c in enumerate(chunks):
            for j in range(3):
                off = c.chunk_start_offset + rng.randrange(c.chunk_length)
                cases[f"flip-chunk{k}-{j}"] = _flip(data, off, rng.randrange(8))
        for name, opcode in (("header", 0x01), ("message-index", 0x07), ("metadata", 0x0C), ("data-end", 0x0F),
                             ("schema", 0x03), ("chunk-index", 0x08), ("statistics", 0x0B), ("footer", 0x02)):
            where = [o for o, op in offsets if op == opcode]
            cases[f"flip-{name}"] = _flip(data, where[len(where) // 2] + 9 + rng.randrange(4), 3)
    if "cut" in kinds:
        for k, (o, op) in enumerate(offsets[::every]):
            cases[f"cut-at-{o}-op{op:#04x}"] = data[:o]
            if k % 3 == 0:
                cases[f"cut-into-{o}"] = data[:o + 1]
        cases["cut-before-last-magic"] = data[:-8]
    if "zero" in kinds:
        for j in range(4):
            off = rng.randrange(8, len(data) - 4096)
            cases[f"zero-4k-at-{off}"] = data[:off] + bytes(4096) + data[off + 4096:]
        c0 = chunks[0].chunk_start_offset
        cases["zero-4k-chunk0"] = data[:c0] + bytes(4096) + data[c0 + 4096:]
    if "special" in kinds:
        cases["last-byte"] = _flip(data, len(data) - 1, 7)
        cases["magic-only"] = data[:8]
        cases["empty"] = b""
        cases["not-mcap"] = b"PK\x03\x04 a zip file, say" + bytes(100)
    return cases


def _previous_outputs(tmp_path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    for name in ("x.rrd", "x.tracks.mcap"):
        (out / name).write_bytes(PREVIOUS)
    (out / "report").mkdir()
    (out / "report" / "report.md").write_bytes(PREVIOUS)
    return out


CLASSES = ("flip", "cut", "zero", "special")


def test_the_first_damage_in_file_order_is_the_one_reported(files, tmp_path):
    """The check decompresses chunks on threads, several in flight: what it reports is still the damage a
    reader in file order meets first (a later chunk's, or a record after it that no longer parses, never)."""
    import io

    from ballistic_sim.recording.mcap_writer import McapWriter

    out, rng = io.BytesIO(), random.Random(5)
    w = McapWriter(out, chunk_size=4096, threads=0)  # many chunks, more than are checked at once
    w.start(profile="ros2", library="test")
    channel = w.register_channel("/noise", "cdr", 0)
    for k in range(300):
        w.add_message(channel, k, rng.randbytes(1000), k, k)
    w.finish()
    data = out.getvalue()
    chunks = make_reader(io.BytesIO(data)).get_summary().chunk_indexes
    assert len(chunks) >= 20
    first, later = chunks[1], chunks[2]  # both in flight at once

    def problem(d: bytes) -> str:
        path = tmp_path / "x.mcap"
        path.write_bytes(d)
        with Recording(path) as rec:
            return rec.problem

    inside = lambda c: c.chunk_start_offset + c.chunk_length - 3  # noqa: E731 - in the chunk's compressed records
    alone = problem(_flip(data, inside(first)))
    assert alone is not None and alone.startswith("damaged: ")
    assert problem(_flip(_flip(data, inside(first)), inside(later))) == alone
    after = [o for o, op in records(data) if o > first.chunk_start_offset]  # read while the chunk is checked
    broken = bytearray(_flip(data, inside(first)))
    broken[after[0] + 1:after[0] + 9] = struct.pack("<Q", 1 << 40)  # a record length past the end of the file
    assert problem(bytes(broken)) == alone
    broken = bytearray(data)
    broken[after[0] + 1:after[0] + 9] = struct.pack("<Q", 1 << 40)
    assert problem(bytes(broken)) not in (None, alone)  # that record alone is damage too, found as such


@pytest.mark.parametrize("kind", CLASSES)
def test_damaged_eruption_recording_is_refused_everywhere(kind, files, tmp_path, capsys):
    """info, replay and rerun: one line naming the file, exit 2, before anything is read or written."""
    bad = tmp_path / "in" / "eruption.mcap"
    bad.parent.mkdir()
    out = _previous_outputs(tmp_path)
    cases = corruptions(files["eruption"], (kind,))
    for k, (case, data) in enumerate(cases.items()):
        bad.write_bytes(data)
        before = snapshot(bad.parent, out)
        commands = [["info", bad], ["rerun", bad, "-o", out / "x.rrd"]]
        if kind != "cut" or k % 3 == 0:  # (replay refuses through the same check; a third of the cuts)
            commands.append(["replay", bad, "--rate", "1000"])
        for argv in commands:
            rc, _, err = run_main(argv, capsys)
            assert rc == 2, (case, argv[0], err)
            assert_refused(rc, err, before, bad.parent, out, fragments=[str(bad)])
            assert "damaged" in err or "not an MCAP file" in err, (case, err)
    assert len(cases) >= {"flip": 14, "cut": 40, "zero": 5, "special": 4}[kind]


@pytest.mark.parametrize("kind", CLASSES)
def test_damaged_observation_is_refused_by_track_and_compare(kind, files, tmp_path, capsys):
    bad = tmp_path / "in" / "obs.mcap"
    bad.parent.mkdir()
    out = _previous_outputs(tmp_path)
    cases = corruptions(files["obs"], (kind,), every=2)  # (the eruption file is cut at every boundary)
    for k, (case, data) in enumerate(cases.items()):
        bad.write_bytes(data)
        before = snapshot(bad.parent, out)
        commands = [["track", bad, "--out", out / "x.tracks.mcap"]]
        if kind != "cut" or k % 3 == 0:  # (compare refuses through the same check; a third of the cuts)
            commands.append(["compare", bad, files["obs"], "--out", out / "new"])
        if k in (0, len(cases) // 2):  # the damaged side second: refused too, after the first was read
            commands.append(["compare", files["obs"], bad, "--out", out / "report", "--no-rrd"])
        for argv in commands:
            rc, _, err = run_main(argv, capsys)
            assert rc == 2, (case, argv[0], err)
            assert_refused(rc, err, before, bad.parent, out, fragments=[str(bad)])
    assert not (out / "new").exists(), "a refused compare leaves no folder it made"


@settings(max_examples=120, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(where=st.floats(0.0, 1.0, exclude_max=True), bit=st.integers(0, 7))
def test_any_flipped_bit_is_found(files, where, bit):
    """Every byte of our files is covered by a CRC or checked structure: no flip goes unnoticed."""
    data = files["eruption"].read_bytes()
    offset = int(where * len(data))
    path = files["eruption"].with_name("flipped.mcap")
    path.write_bytes(_flip(data, offset, bit))
    try:
        with Recording(path) as rec:
            assert rec.problem is not None, f"flip at {offset} bit {bit} not detected"
    except Exception as e:  # noqa: BLE001 - refusing to open it is detection too, if it is one clear error
        from ballistic_sim.recording import RecordingError

        assert isinstance(e, RecordingError), repr(e)


def test_intact_files_pass_every_reader(files, tmp_path, capsys):
    """The baseline the damaged cases are compared with: each command succeeds on the intact files."""
    rc, stdout, err = run_main(["info", files["eruption"]], capsys)
    assert rc == 0 and "intact, complete: the eruption finished" in stdout, err
    rc, _, err = run_main(["rerun", files["eruption"], "-o", tmp_path / "e.rrd"], capsys)
    assert rc == 0 and err == "", err
    rc, _, err = run_main(["track", files["obs"], "--out", tmp_path / "t.mcap"], capsys)
    assert rc == 0, err
    with Recording(tmp_path / "t.mcap") as rec:
        assert rec.intact and rec.complete
    r = subprocess.run([CLI, "replay", str(files["eruption"]), "--rate", "1000"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and f"replayed {SMALL_MESSAGES} messages" in r.stderr, r.stderr


def test_allow_damaged_uses_the_prefix_and_says_what_is_missing(files, tmp_path, capsys):
    data = files["eruption"].read_bytes()
    with open(files["eruption"], "rb") as f:
        second = make_reader(f).get_summary().chunk_indexes[1]
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(_flip(data, second.chunk_start_offset + second.chunk_length // 2))  # the second chunk
    rc, _, err = run_main(["rerun", bad, "-o", tmp_path / "bad.rrd", "--allow-damaged"], capsys)
    assert rc == 0 and err.count("\n") == 1 and "warning" in err, err
    assert f"of {SMALL_MESSAGES} messages recovered" in err, err
    import rerun.chunk as rrc

    entities = {str(c.entity_path) for c in rrc.RrdReader(tmp_path / "bad.rrd").store().stream()}
    assert "/problem" in entities and "/world/bombs" in entities
    obs = files["obs"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(obs[: len(obs) // 3])
    rc, _, err = run_main(["track", cut, "--out", tmp_path / "cut.tracks.mcap", "--allow-damaged"], capsys)
    assert rc == 0 and "warning" in err, err
    with Recording(tmp_path / "cut.tracks.mcap") as rec:  # intact, but honest about its source
        assert rec.intact and rec.complete is False and "truncated" in rec.completion["reason"]
        assert "truncated" in rec.metadata["observation"]["source_problem"]
    rc, _, err = run_main(["compare", cut, files["obs"], "--out", tmp_path / "cmp", "--no-rrd", "--allow-damaged",
                           *NO_FITS], capsys)
    assert rc == 0, err
    report = (tmp_path / "cmp" / "report.md").read_text()
    assert "**Input a (cut.mcap) is damaged: truncated" in report and "messages it holds" in report
    r = subprocess.run([CLI, "replay", str(bad), "--rate", "1000", "--allow-damaged"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "warning" in r.stderr, r.stderr
    assert f"of {SMALL_MESSAGES} messages recovered" in r.stderr, r.stderr


def _eruption_writer(tmp_path, mutate) -> Path:
    """A valid file (every CRC right) whose messages ``mutate`` alters as they are written."""
    from ballistic_sim.physics.scene import apply_overrides, default_scene
    from ballistic_sim.recording.bag import BagWriter
    from ballistic_sim.ros.stream import EruptionStream, StreamConfig
    from ballistic_sim.io.outputs import Outputs

    scene = apply_overrides(default_scene(), [s for s in SMALL[1::2]])
    path = tmp_path / "in" / "odd.mcap"
    path.parent.mkdir()
    with Outputs() as outs, BagWriter(outs.file(path)) as bag:
        for t, topic, data in EruptionStream(StreamConfig(scene=scene, seed=1)).messages():  # CDR bytes
            name, type_name, data = mutate(topic.name, topic.type_name, data)
            if not bag.has_topic(name):
                bag.add_topic(name, type_name, [topic.qos])
            bag.write(name, round(t * 1e9), data)
    return path


ODD_FILES = {
    # garbage payloads: bytes that do not deserialise as the topic's type
    "garbage-clouds": lambda n, ty, d: (n, ty, bytes(reversed(d))[:40] if n == "/eruption/particles" else d),
    "garbage-deposits": lambda n, ty, d: (n, ty, b"\x00\x01\x00\x00" + b"\xff" * 7 if n == "/eruption/deposits" else d),
    # a foreign type on one of our topics
    "string-on-particles": lambda n, ty, d: (n, "std_msgs/msg/String", b"\x00\x01\x00\x00\x03\x00\x00\x00hi\x00")
    if n == "/eruption/particles" else (n, ty, d),
}


@pytest.mark.parametrize("case", list(ODD_FILES))
def test_garbage_and_foreign_messages_are_one_line(case, tmp_path, capsys):
    odd = _eruption_writer(tmp_path, ODD_FILES[case])
    out = _previous_outputs(tmp_path)
    before = snapshot(odd.parent, out)
    rc, stdout, err = run_main(["info", odd], capsys)  # the container is intact: info describes it
    assert rc == 0 and "intact" in stdout, err
    rc, _, err = run_main(["rerun", odd, "-o", out / "x.rrd"], capsys)
    topic = "/eruption/deposits" if case == "garbage-deposits" else "/eruption/particles"
    assert_refused(rc, err, before, odd.parent, out, fragments=[str(odd), topic])


def test_foreign_channel_encoding_is_refused_by_readers(tmp_path, capsys):
    """A channel we do not know (JSON encoding, foreign schema) is listed by info and skipped by rerun;
    replay cannot publish it and says so."""
    from mcap.writer import Writer

    path = tmp_path / "in" / "foreign.mcap"
    path.parent.mkdir()
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("Foo", "jsonschema", b"{}")
        cid = w.register_channel("/foreign", "json", sid)
        w.add_message(cid, log_time=1, data=b"{}", publish_time=1)
        w.finish()
    rc, stdout, err = run_main(["info", path], capsys)
    assert rc == 0 and "/foreign" in stdout and "completion not recorded" in stdout, err
    rc, _, err = run_main(["rerun", path, "-o", tmp_path / "f.rrd"], capsys)
    assert rc == 0, err
    rc, _, err = run_main(["replay", path, "--rate", "1000"], capsys)
    assert_one_line_error(rc, err, "/foreign")


def test_compare_with_invalid_metadata_yaml_is_one_line(tmp_path, capsys):
    """The scene stored in the metadata is YAML that does not parse: one line, not a parser dump."""
    from ballistic_sim.io.outputs import Outputs
    from ballistic_sim.recording.bag import BagWriter

    from ballistic_sim.ros.topics import STREAM_QOS

    src = tmp_path / "in" / "obs.mcap"
    src.parent.mkdir()
    rc, _, err = run_main(["import-observation", SYN, "--out", src], capsys)
    assert rc == 0, err
    with Recording(src) as rec, Outputs() as outs, BagWriter(outs.file(tmp_path / "in" / "badyaml.mcap")) as bag:
        bag.add_metadata("observation", dict(rec.metadata["observation"], scene_yaml="camera: {position: [0, 0\nname: ["))
        for name, t in rec.topics.items():
            bag.add_topic(name, t.type_name, [STREAM_QOS])
        for m in rec.messages():
            bag.write(m.topic, m.log_time, m.data)
    out = _previous_outputs(tmp_path)
    before = snapshot(src.parent, out)
    rc, _, err = run_main(["compare", tmp_path / "in" / "badyaml.mcap", src, "--out", out / "report"], capsys)
    assert_refused(rc, err, before, src.parent, out, fragments=["badyaml.mcap", "invalid YAML", "line"])


# -- run folders through plot and info ---------------------------------------------------------------------
FOLDER_DAMAGE = {
    "changed-file": lambda d: (d / "deposits.parquet").write_bytes(_flip((d / "deposits.parquet").read_bytes(), 100)),
    "missing-file": lambda d: (d / "summary.json").unlink(),
    "damaged-manifest": lambda d: (d / MANIFEST).write_text("{not json"),
    "commit-cut-short": lambda d: ((d / MANIFEST).rename(d / f".{MANIFEST}.k1ll3d.tmp")),
}


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    from ballistic_sim.cli import main

    d = tmp_path_factory.mktemp("run") / "run"
    assert main(["simulate", *SMALL, "--out", str(d)]) == 0 and check_folder(d).verified
    return d


@pytest.mark.parametrize("case", list(FOLDER_DAMAGE))
def test_damaged_run_folder_is_refused_by_plot_and_info(case, run_folder, tmp_path, capsys):
    import shutil

    d = tmp_path / "run"
    shutil.copytree(run_folder, d)
    FOLDER_DAMAGE[case](d)
    (d / "deposit_map.png").write_bytes(PREVIOUS)  # an earlier plot, which a refused one leaves alone
    before = snapshot(d)
    for argv in (["plot", d], ["info", d]):
        rc, _, err = run_main(argv, capsys)
        assert_refused(rc, err, before, d, fragments=[str(d)])
    rc, _, err = run_main(["plot", d, "--allow-damaged", "--out", tmp_path / "pngs"], capsys)
    if case == "changed-file" and rc == 2:  # the altered table may not even read: the warning, then one error
        warning, error = err.splitlines()
        assert "warning" in warning and "error" in error and "deposits.parquet" in error and "Traceback" not in err
    else:
        assert rc == 0 and "warning" in err and (tmp_path / "pngs" / "deposit_map.png").is_file(), err


def test_plot_reads_the_tables_the_manifest_lists(run_folder, tmp_path, capsys):
    """--format csv over a Parquet run: the stale deposits.parquet goes, and plot reads the CSV."""
    import shutil

    d = tmp_path / "run"
    shutil.copytree(run_folder, d)
    rc, _, err = run_main(["simulate", *SMALL, "--seed", "9", "--format", "csv", "--out", d], capsys)
    assert rc == 0, err
    assert not (d / "deposits.parquet").exists() and not (d / "collisions.parquet").exists()
    assert check_folder(d).verified and "deposits.csv" in check_folder(d).files
    rc, _, err = run_main(["plot", d], capsys)
    assert rc == 0, err
    (d / MANIFEST).unlink()  # a folder by hand (or an older version): read as it is
    rc, _, err = run_main(["plot", d], capsys)
    assert rc == 0, err
    rc, stdout, _ = run_main(["info", d], capsys)
    assert rc == 0 and "unverified" in stdout


@pytest.fixture(scope="module")
def csv_run(tmp_path_factory):
    from ballistic_sim.cli import main

    d = tmp_path_factory.mktemp("csv") / "run"
    assert main(["simulate", *map(str, SMALL), "--format", "csv", "--out", str(d)]) == 0
    return d


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(["deposits.csv", "summary.json", "scene.yaml"]), cut=st.integers(0, 400),
       junk=st.binary(max_size=40))
def test_a_hand_made_run_folder_with_garbage_plots_or_says_why(csv_run, tmp_path_factory, name, cut, junk):
    """No manifest to check against (by hand): whatever the files hold, plot draws or gives one line."""
    import shutil

    from ballistic_sim.cli import main

    d = tmp_path_factory.mktemp("hand") / "run"
    shutil.copytree(csv_run, d)
    (d / MANIFEST).unlink()
    (d / name).write_bytes((d / name).read_bytes()[:cut] + junk)
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["plot", str(d)])
    assert rc == 0 or (rc == 2 and err.getvalue().count("\n") == 1), err.getvalue()


def test_a_new_run_takes_the_old_runs_plots_and_recording_with_it(tmp_path, capsys):
    d = tmp_path / "run"
    (tmp_path / "mine.txt").write_text("the user's own")
    rc, _, err = run_main(["simulate", *SMALL, "--out", d, "--mcap", d / "e.mcap"], capsys)
    assert rc == 0, err
    (d / "notes.txt").write_text("mine, in the folder")
    assert run_main(["plot", d], capsys)[0] == 0
    assert {"e.mcap", "deposit_map.png", "distance_histogram.png"} <= set(check_folder(d).files)
    rc, _, err = run_main(["simulate", *SMALL, "--seed", "4", "--out", d], capsys)
    assert rc == 0, err
    assert sorted(p.name for p in d.iterdir()) == ["collisions.parquet", "deposits.parquet", MANIFEST, "notes.txt",
                                                   "scene.yaml", "summary.json"]


# -- output paths that collide with inputs or with each other -----------------------------------------------
def _collision_cases(tmp: Path, files: dict) -> dict:
    """name -> argv; each must be refused before anything is written."""
    e, o = tmp / "in" / "e.mcap", tmp / "in" / "obs.mcap"
    scene = tmp / "in" / "scene.yaml"
    (tmp / "in").mkdir()
    e.write_bytes(files["eruption"].read_bytes())
    o.write_bytes(files["obs"].read_bytes())
    scene.write_text("# my scene, with comments\nseed: 3\nbursts: {last_burst_time: 1}\n")
    (tmp / "in" / "link.mcap").symlink_to(e)
    os.link(e, tmp / "in" / "hard.mcap")
    os.link(o, tmp / "in" / "obs-hard.mcap")
    obsdir = tmp / "in" / "obsdir"
    import shutil

    shutil.copytree(SYN, obsdir)
    run = tmp / "in" / "run"
    run.mkdir()
    (run / "report.md").symlink_to(e)
    return {
        "rerun-same-path": ["rerun", e, "-o", e],
        "rerun-other-spelling": ["rerun", e, "-o", tmp / "in" / ".." / "in" / "e.mcap"],
        "rerun-symlink": ["rerun", e, "-o", tmp / "in" / "link.mcap"],
        "rerun-hard-link": ["rerun", e, "-o", tmp / "in" / "hard.mcap"],
        "simulate-mcap-over-scene": ["simulate", scene, "--mcap", scene],
        "simulate-rrd-over-scene": ["simulate", scene, "--rrd", scene],
        "simulate-out-holds-scene": ["simulate", scene, *SMALL, "--out", tmp / "in"],
        "simulate-mcap-and-rrd-same": ["simulate", *SMALL, "--mcap", tmp / "x", "--rrd", tmp / "x"],
        "simulate-mcap-and-rrd-spelled-apart": ["simulate", *SMALL, "--mcap", tmp / "x", "--rrd", tmp / "in" / ".." / "x"],
        "simulate-mcap-is-run-file": ["simulate", *SMALL, "--out", tmp / "r", "--mcap", tmp / "r" / "summary.json"],
        "track-over-input": ["track", o, "--out", o],
        "track-hard-link": ["track", o, "--out", tmp / "in" / "obs-hard.mcap"],
        "import-over-timestamps": ["import-observation", obsdir, "--out", obsdir / "timestamps.csv"],
        "import-into-frames": ["import-observation", obsdir, "--out", obsdir / "frames" / "x.mcap"],
        "compare-report-links-to-input": ["compare", e, o, "--out", run],
        "ensemble-out-holds-scene": ["ensemble", scene, "--runs", "1", "--out", tmp / "in"],
    }


@pytest.mark.parametrize("case", ["rerun-same-path", "rerun-other-spelling", "rerun-symlink", "rerun-hard-link",
                                  "simulate-mcap-over-scene", "simulate-rrd-over-scene", "simulate-out-holds-scene",
                                  "simulate-mcap-and-rrd-same", "simulate-mcap-and-rrd-spelled-apart",
                                  "simulate-mcap-is-run-file", "track-over-input", "track-hard-link",
                                  "import-over-timestamps", "import-into-frames", "compare-report-links-to-input",
                                  "ensemble-out-holds-scene"])
def test_output_colliding_with_an_input_or_another_output_is_refused(case, files, tmp_path, capsys):
    argv = _collision_cases(tmp_path, files)[case]
    before = snapshot(tmp_path)
    started = time.monotonic()
    rc, _, err = run_main(argv, capsys)
    assert_refused(rc, err, before, tmp_path)
    assert any(w in err for w in ("would overwrite the input", "cannot share a file", "inside the input folder")), err
    assert time.monotonic() - started < 20, "refused up front, not after the work"


def test_record_refuses_the_same_output_twice(tmp_path):
    r = subprocess.run([str(Path(sys.prefix) / "bin" / "record"), "-o", str(tmp_path / "x"), "--rrd",
                        str(tmp_path / "x")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "cannot share a file" in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


# -- full disk ------------------------------------------------------------------------------------------------
needs_dev_full = pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full here")


def _full_disk_cases(tmp: Path, files: dict, run_folder: Path) -> dict:
    """name -> (argv, the folder whose members are made /dev/full symlinks, which members)."""
    return {
        "simulate-mcap": (["simulate", *SMALL, "--mcap", "/dev/full"], None, ()),
        "simulate-rrd": (["simulate", *SMALL, "--rrd", "/dev/full"], None, ()),
        "simulate-out-parquet": (["simulate", *SMALL, "--out", tmp / "run"], tmp / "run", ("collisions.parquet",)),
        "simulate-out-csv": (["simulate", *SMALL, "--format", "csv", "--out", tmp / "run"], tmp / "run",
                             ("deposits.csv",)),
        "simulate-out-summary": (["simulate", *SMALL, "--out", tmp / "run"], tmp / "run", ("summary.json",)),
        "plot": (["plot", tmp / "run"], tmp / "run", ("distance_histogram.png",)),
        "rerun": (["rerun", files["eruption"], "-o", "/dev/full"], None, ()),
        "track": (["track", files["obs"], "--out", "/dev/full"], None, ()),
        "import-observation": (["import-observation", SYN, "--out", "/dev/full"], None, ()),
        "compare": (["compare", files["tracks"], files["tracks"], "--out", tmp / "run", "--no-rrd", *NO_FITS],
                    tmp / "run", ("report.md",)),
        "compare-rrd": (["compare", files["tracks"], files["tracks"], "--out", tmp / "run", *NO_FITS], tmp / "run",
                        ("compare.rrd",)),
        "ensemble": (["ensemble", *SMALL, "--runs", "2", "--workers", "1", "--no-progress", "--out", tmp / "run"],
                     tmp / "run", ("hazard.nc",)),
    }


@needs_dev_full
@pytest.mark.parametrize("case", ["simulate-mcap", "simulate-rrd", "simulate-out-parquet", "simulate-out-csv",
                                  "simulate-out-summary", "plot", "rerun", "track", "import-observation", "compare",
                                  "compare-rrd", "ensemble"])
def test_full_disk_is_one_line_and_leaves_the_previous_outputs(case, files, run_folder, tmp_path, capsys):
    import shutil

    argv, folder, members = _full_disk_cases(tmp_path, files, run_folder)[case]
    if folder is not None:
        shutil.copytree(run_folder, folder)  # a previous run, whose files must survive
        for name in members:
            (folder / name).unlink(missing_ok=True)
            (folder / name).symlink_to("/dev/full")
    before = snapshot(tmp_path)
    rc, _, err = run_main(argv, capsys)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode), "the device itself was replaced or removed"
    assert_refused(rc, err, before, tmp_path, fragments=["disk is full"])
    if folder is not None:
        assert check_folder(folder).problem is None or members[0] in check_folder(folder).problem


TINY_FS_SCRIPT = r'''
set -u
mount -t tmpfs -o size=96k tmpfs "$1" || exit 77
cd "$1"
B="$2"
cp -r "$3" run || exit 78                                  # a previous, small run: it fits
sha256sum run/* > before.txt
"$B" simulate --set bursts.last_burst_time=4 --out run 2> err.txt; echo "rc=$?"
cat err.txt
sha256sum -c --quiet before.txt && echo "previous run intact"
echo "temporaries in run: $(ls -a run | grep -c '\.tmp$')"
"$B" simulate --set bursts.last_burst_time=1 --mcap big.mcap 2>> err.txt; echo "rc=$?"  # 0.5 MB
cat err.txt
echo "temporaries here: $(ls -a | grep -c '\.tmp$')"
test -e big.mcap && echo "big.mcap exists"
exit 0
'''


def test_a_real_full_file_system_midway(run_folder, tmp_path):
    """A 96 kB tmpfs in a private mount namespace: the disk fills in the middle of writing (not at the
    first byte, as with /dev/full); the previous run survives and no temporary is left."""
    if subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode != 0:
        pytest.skip("unprivileged mount namespaces are not allowed here")
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    r = subprocess.run(["unshare", "-rm", "sh", "-c", TINY_FS_SCRIPT, "sh", str(mnt), CLI, str(run_folder)],
                       capture_output=True, text=True, timeout=300)
    if r.returncode == 77:
        pytest.skip("tmpfs cannot be mounted in a user namespace here")
    out = r.stdout
    assert r.returncode == 0, r.stdout + r.stderr
    assert out.count("rc=2") == 2, out
    assert "previous run intact" in out and "disk is full" in out and "Traceback" not in out, out
    assert "temporaries in run: 0" in out and "temporaries here: 0" in out and "big.mcap exists" not in out, out


# -- failed and interrupted runs over previous outputs -------------------------------------------------------
def test_failed_run_leaves_previous_outputs_byte_identical(tmp_path, capsys):
    rc, _, err = run_main(["simulate", *SMALL, "--out", tmp_path / "run", "--mcap", tmp_path / "e.mcap",
                           "--rrd", tmp_path / "e.rrd"], capsys)
    assert rc == 0, err
    before = snapshot(tmp_path)
    rc, _, err = run_main(["simulate", *SMALL, "--set", "limits.max_events=20", "--engine", "python",
                           "--out", tmp_path / "run", "--mcap", tmp_path / "e.mcap", "--rrd", tmp_path / "e.rrd"],
                          capsys)
    assert_refused(rc, err, before, tmp_path, fragments=["limits.max_events"])
    rc, _, err = run_main(["simulate", *SMALL, "--set", "limits.max_events=20", "--out", tmp_path / "new"], capsys)
    assert rc == 2 and not (tmp_path / "new").exists(), "a failed run leaves no folder it created"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_leaves_previous_outputs_and_no_temporary(sig, tmp_path):
    (tmp_path / "e.mcap").write_bytes(PREVIOUS)
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "summary.json").write_bytes(PREVIOUS)
    before = snapshot(tmp_path)
    # 2e4 bombs: the recording takes seconds, so the signal comes while it writes (Table 2's takes ~0.5 s)
    proc = subprocess.Popen([CLI, "simulate", "--mcap", str(tmp_path / "e.mcap"), "--out", str(tmp_path / "run"),
                             "--set", "bursts.particles_per_burst.mean=200"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".e.mcap.*.tmp")) and time.monotonic() < deadline:
        time.sleep(0.05)  # until it is writing
    time.sleep(0.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert snapshot(tmp_path) == before and not list(tmp_path.rglob(".*.tmp"))


def test_a_dropped_interrupt_still_stops_the_commit(tmp_path, capfd):
    """Python drops an exception raised while C code calls back into Python (numba's compiler does, to cache
    what it compiled): CI once saw a SIGTERM's KeyboardInterrupt vanish that way, and the run landed. The
    CLI's handler remembers the signal, so the commit refuses, the previous output stays, and the dropped
    exception prints no traceback."""
    import ctypes

    from ballistic_sim.cli import _terminate_as_interrupt
    from ballistic_sim.io.outputs import Outputs, forget_signals, interrupt

    target = tmp_path / "out.bin"
    target.write_bytes(PREVIOUS)
    callback = ctypes.CFUNCTYPE(None)(lambda: interrupt(signal.SIGTERM, None))
    try:
        with pytest.raises(KeyboardInterrupt), _terminate_as_interrupt():
            with Outputs() as outs:
                outs.file(target).write_bytes(b"new")
                callback()  # the KeyboardInterrupt raised in it does not get out
    finally:
        forget_signals()
    assert "Traceback" not in capfd.readouterr().err
    assert target.read_bytes() == PREVIOUS and not list(tmp_path.glob(".*.tmp"))
    with Outputs() as outs:  # forgotten: the next run commits
        outs.file(target).write_bytes(b"new")
    assert target.read_bytes() == b"new"


def test_broken_pipe_is_quiet(files):
    r = subprocess.run(f"'{CLI}' info '{files['eruption']}' | true; echo status ${{PIPESTATUS[0]}}", shell=True,
                       executable="/bin/bash", capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "status 141" and r.stderr == "", r.stdout + r.stderr


# -- the output pattern itself --------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(old=st.sets(st.sampled_from("abcdef"), max_size=4), new=st.sets(st.sampled_from("abcdef"), min_size=1),
       fail_after=st.one_of(st.none(), st.integers(0, 5)), data=st.binary(max_size=64))
def test_a_folder_holds_one_run_whatever_fails(tmp_path_factory, old, new, fail_after, data):
    """A folder commit replaces exactly the previous run's files (others untouched, stale ones removed);
    a failure after any number of writes leaves it byte for byte as it was."""
    from ballistic_sim.io.outputs import Outputs

    d = tmp_path_factory.mktemp("unit")
    with Outputs() as outs:
        run = outs.folder(d, "--out", "test")
        for name in sorted(old):
            run.file(name).write_bytes(b"old " + name.encode())
    (d / "mine.txt").write_bytes(b"not the run's")
    before = snapshot(d)

    class Boom(Exception):
        pass

    try:
        with Outputs() as outs:
            run = outs.folder(d, "--out", "test")
            for k, name in enumerate(sorted(new)):
                if fail_after is not None and k == fail_after:
                    raise Boom
                run.file(name).write_bytes(data + name.encode())
            if fail_after is not None and fail_after >= len(new):
                raise Boom
    except Boom:
        assert snapshot(d) == before
    else:
        assert {p.name for p in d.iterdir()} == set(new) | {"mine.txt", MANIFEST}
        assert check_folder(d).verified and set(check_folder(d).files) == set(new)
    assert not list(d.glob(".*.tmp"))
