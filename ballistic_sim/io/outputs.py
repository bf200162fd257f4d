"""How every command writes its outputs: never over an input, never half a file, never a mixed folder.

1. Claim before the work. A command opens ``Outputs(inputs=...)`` and claims each output (``file``,
   ``folder``) before it computes anything. Refused there, as one line: an output that is an input
   (the same path, a symlink to it, or a hard link: the same inode), one claimed twice, a file path
   that is a folder, a folder that cannot be created, a place where no file can be created (the claim
   creates the temporary at once, so an unwritable target fails before the work, not after it).
2. Write beside the target. Each output is written to a temporary ``.NAME.XXXXXXXX.tmp`` in the
   target's own folder (so the final rename is atomic and never crosses file systems); write errors
   (a full disk, ...) are one line naming the target. A target that is a device or a pipe
   (``/dev/null``, ``/dev/full``) is written directly: there is nothing there to protect.
3. Commit together. ``commit`` (on leaving the ``with`` block without an error) flushes every
   temporary to disk and renames it over its target, SIGINT/SIGTERM held off meanwhile. A folder's
   manifest (``manifest.py``) is removed first and written last, and the files its previous manifest
   listed that this run did not write are removed, so a folder always holds one run.
4. Anything else (an error, Ctrl-C, a failed run) removes every temporary and the folders the claims
   created: the previous outputs stay byte for byte as they were.

A process killed outright (SIGKILL, power loss) cannot clean up: it leaves its ``.NAME.*.tmp`` beside
the target, and the target as it was. A signal whose KeyboardInterrupt Python dropped (raised while C
code called back into Python: numba's compiler does, to cache what it compiled) still stops the
commit: the CLI's handler (``interrupt``) records it, and ``commit`` refuses after one.
"""
from __future__ import annotations

import errno
import os
import signal
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator

from ..errors import UserError

__all__ = ["OutputError", "Outputs", "OutputFile", "OutputFolder", "forget_signals", "interrupt", "output_file", "why"]

TEMP_SUFFIX = ".tmp"
_signalled = False  # a SIGINT/SIGTERM reached ``interrupt`` (whether or not its KeyboardInterrupt got through)


def interrupt(signum, frame):
    """The CLI's SIGINT/SIGTERM handler: unwind as Ctrl-C does, and remember it for ``commit``."""
    global _signalled
    _signalled = True
    raise KeyboardInterrupt


def forget_signals() -> None:
    global _signalled
    _signalled = False


class OutputError(UserError):
    """An output that cannot be claimed or written; the message names it."""


def why(e: OSError) -> str:
    """An OSError in a few words (``the disk is full``, ``Permission denied``)."""
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        return "the disk is full"
    return e.strerror or str(e) or type(e).__name__


def _real(path: Path) -> Path:
    """The path with every symlink followed (a dangling one too): where the bytes really go."""
    return Path(os.path.realpath(path))


def _same(a: Path, b: Path) -> bool:
    if _real(a) == _real(b):
        return True
    try:
        return os.path.samefile(a, b)  # hard links: the same inode under another name
    except OSError:
        return False


def _inside(path: Path, folder: Path) -> bool:
    return _real(folder) in _real(path).parents


class _GuardedStream:
    """A binary file whose OS errors are OutputErrors naming the target (not the temporary)."""

    def __init__(self, out: "OutputFile"):
        self._out = out
        with out._guard():
            self._f = open(out.path, "wb")

    def write(self, data) -> int:
        with self._out._guard():
            return self._f.write(data)

    def tell(self) -> int:
        with self._out._guard():
            return self._f.tell()

    def flush(self) -> None:
        with self._out._guard():
            self._f.flush()

    def close(self) -> None:
        if not self._f.closed:
            with self._out._guard():
                self._f.close()

    @property
    def closed(self) -> bool:
        return self._f.closed

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class OutputFile:
    """One claimed output file. Write it through ``open()``, ``write_bytes``/``write_text`` or
    ``with out.writing() as path:`` (for libraries that want a path); ``target`` is where it goes."""

    def __init__(self, target: Path, label: str):
        self.target = target
        self.label = label
        self.real = _real(target)
        self.direct = self.real.exists() and not self.real.is_file() and not self.real.is_dir()
        self.written = False
        self.committed = False
        if self.direct:  # a device or a pipe: written as it is, nothing to rename
            self.path = self.real
            return
        with self._guard():
            fd, name = tempfile.mkstemp(dir=self.real.parent, prefix=f".{self.real.name}.", suffix=TEMP_SUFFIX)
        os.close(fd)
        self.path = Path(name)

    def __repr__(self) -> str:
        return f"OutputFile({str(self.target)!r})"

    @contextmanager
    def _guard(self) -> Iterator[None]:
        try:
            yield
        except OSError as e:
            raise OutputError(f"cannot write {self.target}: {why(e)}") from None

    @contextmanager
    def writing(self) -> Iterator[Path]:
        """``with out.writing() as path: library.save(..., path)``: OS errors name the target. A library
        never gets a device's own path (pyarrow deletes the file it failed to write: /dev/full itself):
        it writes a temporary whose bytes are then copied to the device."""
        self.written = True
        if not self.direct:
            with self._guard():
                yield self.path
            return
        with self._guard():
            fd, name = tempfile.mkstemp(prefix=f".{self.real.name}.", suffix=TEMP_SUFFIX)
        os.close(fd)
        try:
            with self._guard():
                yield Path(name)
            with self._guard(), open(name, "rb") as src, open(self.path, "wb") as dst:
                for block in iter(lambda: src.read(1 << 20), b""):
                    dst.write(block)
        finally:
            os.unlink(name)

    def open(self) -> _GuardedStream:
        self.written = True
        return _GuardedStream(self)

    def write_bytes(self, data: bytes) -> None:
        with self.open() as f:
            f.write(data)

    def write_text(self, text: str) -> None:
        self.write_bytes(text.encode("utf-8"))

    def _discard(self) -> None:
        if not self.direct and not self.committed:
            self.path.unlink(missing_ok=True)


class OutputFolder:
    """A claimed output folder: its files are claimed with ``file(name)``; committed as one run with a
    manifest (``manifest.py``), replacing whatever run the folder held before."""

    def __init__(self, outputs: "Outputs", path: Path, label: str, command: str, extends: bool = False):
        from .manifest import MANIFEST

        self.path, self.label, self.command, self.extends = path, label, command, extends
        self._outputs = outputs
        self.files: dict[str, OutputFile] = {}
        self.manifest = outputs.file(path / MANIFEST, f"in {label} {path}")  # written by the commit, last

    def file(self, name: str) -> OutputFile:
        if name not in self.files:
            self._outputs.file(self.path / name, f"in {self.label} {self.path}")  # registers it here
        return self.files[name]


class Outputs:
    """The outputs of one command: ``with Outputs(inputs=[...]) as outs: f = outs.file(path, "--out")``;
    committed when the block completes, discarded (the previous outputs untouched) when it fails."""

    def __init__(self, inputs: Iterable = (), input_folders: Iterable = ()):
        self.inputs = [Path(p) for p in inputs if p is not None]
        self.input_folders = [Path(p) for p in input_folders if p is not None]
        self._files: list[OutputFile] = []
        self._folders: list[OutputFolder] = []
        self._scratch: list[OutputFile] = []
        self._created: list[Path] = []  # folders made by claims, removed again (when empty) on failure

    # -- claims --------------------------------------------------------------------------------------
    def file(self, path, label: str = "output") -> OutputFile:
        """Claim the output file ``path`` (``label`` says which argument gave it, for messages)."""
        path = Path(path)
        real = _real(path)
        if real.is_dir():
            raise OutputError(f"output {path} ({label}) is a folder; expected a file path")
        if not real.exists() and not real.parent.is_dir():
            raise OutputError(f"cannot write {path}: folder {path.parent} does not exist")
        self._check_not_input(path, label)
        for other in self._files:
            if _same(path, other.target):
                raise OutputError(f"output {path} ({label}) is also the output of {other.label}: two outputs "
                                  "cannot share a file")
        out = OutputFile(path, label)
        self._files.append(out)
        for folder in self._folders:  # a file written into a claimed folder is part of its run
            if _real(path.parent) == _real(folder.path):
                folder.files.setdefault(path.name, out)
        return out

    def folder(self, path, label: str = "--out", command: str = "", extends: bool = False) -> OutputFolder:
        """Claim the output folder ``path`` (created if missing) for one run of ``command``; ``extends``:
        add to the run the folder holds (its manifest keeps the files it lists) instead of replacing it."""
        path = Path(path)
        self._check_not_input(path, label)
        for other in self._folders:
            if _same(path, other.path):
                raise OutputError(f"output folder {path} ({label}) is also the one of {other.label}")
        folder = OutputFolder(self, self.dir(path, label), label, command, extends)
        self._folders.append(folder)
        return folder

    def dir(self, path, label: str = "--out") -> Path:
        """An output folder (created if missing) for loose files: no manifest, as ``plot`` writes beside a
        run's own files."""
        path = Path(path)
        if path.exists() and not path.is_dir():
            raise OutputError(f"cannot create output folder {path} ({label}): a file of that name exists")
        self._make_dirs(path)
        return path

    def scratch(self, beside: OutputFile, suffix: str) -> OutputFile:
        """A working file next to ``beside``'s target (in the temporary folder when that is a device),
        never committed: removed at the end whatever happens."""
        place = Path(tempfile.gettempdir()) / "ballistic_sim" if beside.direct else beside.real
        out = OutputFile(place.with_name(place.name + suffix), f"the working file of {beside.label}")
        self._scratch.append(out)
        return out

    def _check_not_input(self, path: Path, label: str) -> None:
        for i in self.inputs:
            if i.exists() and _same(path, i):
                link = "" if _real(path) == _real(i) else " (a hard link to it)"
                raise OutputError(f"output {path} ({label}) would overwrite the input {i}{link}")
        for d in self.input_folders:
            if _same(path, d) or _inside(path, d):
                raise OutputError(f"output {path} ({label}) is inside the input folder {d}")

    def _make_dirs(self, path: Path) -> None:
        missing = [p for p in (path, *path.parents) if not p.exists()]
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(f"cannot create output folder {path}: {why(e)}") from None
        self._created += missing  # innermost first
        if not os.access(path, os.W_OK | os.X_OK):
            raise OutputError(f"cannot write into output folder {path}: permission denied")

    # -- the end -------------------------------------------------------------------------------------
    def commit(self) -> None:
        """Rename every written output into place (folders: manifest removed first, written last)."""
        from .manifest import Commit

        if _signalled:  # its KeyboardInterrupt was dropped on the way: the run must not land
            raise KeyboardInterrupt
        manifests = {folder.manifest for folder in self._folders}
        pending = [f for f in self._files if f.written and not f.committed and f not in manifests]
        if not pending:
            return
        with _signals_held():
            for f in pending:
                _sync_and_chmod(f)
            commits = [Commit(folder) for folder in self._folders if any(f in pending for f in folder.files.values())]
            for c in commits:
                _sync_and_chmod(c.manifest)
                c.withdraw_old()
            for f in pending:
                if not f.direct:
                    with f._guard():
                        os.replace(f.path, f.real)
                f.committed = True
            for c in commits:
                c.publish(keep=lambda path: any(_same(path, i) for i in self.inputs if i.exists()))
            for folder in {f.real.parent for f in pending}:
                _sync_dir(folder)
        self._created.clear()  # they hold outputs now

    def discard(self) -> None:
        for f in self._files:
            f._discard()
        for f in self._scratch:
            f._discard()
        for folder in self._created:
            try:
                folder.rmdir()  # only if empty: never what someone else put there meanwhile
            except OSError:
                pass

    def __enter__(self) -> "Outputs":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        try:
            if exc_type is None:
                self.commit()
        finally:
            self.discard()  # what was not committed (unwritten claims, scratch files, a failed run)
        return False


@contextmanager
def output_file(target, label: str = "output") -> Iterator[OutputFile]:
    """``target`` as an OutputFile: one the caller claimed (and commits), or a path, which gets its own
    ``Outputs`` committed when the block completes. Lets a writer serve both the CLI and a library call."""
    if isinstance(target, OutputFile):
        yield target
        return
    with Outputs() as outs:
        yield outs.file(target, label)


# -- helpers ---------------------------------------------------------------------------------------------
_UMASK: int | None = None


def _default_mode() -> int:
    global _UMASK
    if _UMASK is None:
        _UMASK = os.umask(0)
        os.umask(_UMASK)
    return 0o666 & ~_UMASK


def _sync_and_chmod(f: OutputFile) -> None:
    """Contents on disk before the rename; the mode of the file it replaces (else the umask's)."""
    if f.direct:
        return
    with f._guard():
        mode = stat.S_IMODE(f.real.stat().st_mode) if f.real.is_file() else _default_mode()
        os.chmod(f.path, mode)
        fd = os.open(f.path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _sync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT/SIGTERM wait until the renames are done (then arrive as usual)."""
    held = {signal.SIGINT, signal.SIGTERM}
    try:
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (ValueError, OSError):  # not supported here: commit unprotected
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
