"""Files asvdock writes: each one complete or absent, and no result replaced without being asked.

A result file is written beside its final name under a temporary name, synced to disk and renamed
over the final name in one step (``os.replace``), so that a crash at any moment leaves either the
old file or the new one, never a truncated one. Before a command does any work it checks that its
output folder can be written and that it holds no earlier result of the same kind
(:func:`prepare_output`); ``overwrite`` replaces them.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path


class OutputError(OSError):
    """An output folder that cannot be written, or that holds a result the command would replace."""


@contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; renamed over ``path`` when the block ends without an
    error (after an fsync), removed when it raises. For writers that take a file name (matplotlib,
    Pillow, imageio): ``with atomic_output(out / "a.png") as temporary: fig.savefig(temporary)``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        with temporary.open("rb") as stream:
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o644)  # mkstemp makes it private; results are meant to be read
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_text_atomically(path: str | Path, text: str) -> None:
    """Replace ``path`` by ``text`` (UTF-8) in one step (:func:`atomic_output`)."""
    with atomic_output(path) as temporary:
        temporary.write_text(text, encoding="utf-8")


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes (read in blocks of 1 MiB)."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def prepare_output(out: str | Path, results: Iterable[str], overwrite: bool = False) -> Path:
    """Check, before any work, that ``out`` is a folder this process can write, or one it can create, and
    that it holds none of ``results`` (file names) unless ``overwrite``; raises :class:`OutputError`
    naming the folder and the files, with the way out. Nothing is created: the results' writers make the
    folder when they write, so that a command stopped by a later error leaves no empty folder behind."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: exists and is not a folder")
    existing_folder = next(folder for folder in (out, *out.absolute().parents) if folder.exists())
    if not existing_folder.is_dir():
        raise OutputError(f"--out {out}: {existing_folder} is not a folder")
    try:
        handle, probe = tempfile.mkstemp(dir=existing_folder, prefix=".write-check.")
        os.close(handle)
        os.remove(probe)
    except OSError as error:
        raise OutputError(f"--out {out}: cannot write there ({error.strerror or error})") from error
    existing = sorted(name for name in results if (out / name).exists())
    if existing and not overwrite:
        raise OutputError(
            f"--out {out}: already holds {', '.join(existing)} of an earlier run; "
            "give another --out, or --overwrite to replace them"
        )
    return out
