"""Files written whole or not at all (the pieces report/output.py and report/mcap.py share):
:func:`atomic_path` (a temporary file in the same folder, flushed to disk, then renamed over the
target), :func:`write_json` (strict JSON: a value that is not finite is written as null and
counted), :func:`finite_json`, and :class:`OutputError`, an operating-system error that names
the file (the CLI exits 1 on it, never 2)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np

__all__ = ["OutputError", "atomic_path", "finite_json", "write_json"]


class OutputError(OSError):
    """An operating-system error while writing an output file: ``path`` the file (or folder),
    ``reason`` the system's words (``strerror``). Not bad input: the CLI exits 1 on it."""

    def __init__(self, path: str | os.PathLike, err: OSError) -> None:
        super().__init__(err.errno, err.strerror or str(err), os.fspath(path))
        self.path = os.fspath(path)
        self.reason = err.strerror or str(err)

    def __str__(self) -> str:
        return f"cannot write {self.path}: {self.reason}"


@contextlib.contextmanager
def _writing(path: str | os.PathLike) -> Iterator[None]:
    """Turn an OSError (not already an OutputError) into an OutputError naming ``path``."""
    try:
        yield
    except OutputError:
        raise
    except OSError as e:
        raise OutputError(path, e) from e


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder (same suffix, so writers that go by the
    suffix, like matplotlib's, pick the same format); when the block ends without an exception
    the file is flushed to disk (fsync) and renamed over ``path`` (os.replace: atomic on POSIX);
    otherwise it is removed and ``path`` is left as it was."""
    path = Path(path)
    with _writing(path):
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        with _writing(path):
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp_path, 0o666 & ~umask)  # as open() would have made it (mkstemp: 0600)
            yield tmp_path
            with open(tmp_path, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise


def finite_json(obj: Any) -> tuple[Any, int]:
    """A copy of ``obj`` (dicts, lists, tuples, numbers, strings, None, NumPy scalars and
    arrays) that strict JSON can hold: each float that is not finite becomes None; NumPy values
    become plain Python ones. Returns (copy, how many values were replaced)."""
    count = 0

    def walk(o):
        nonlocal count
        if isinstance(o, bool) or o is None or isinstance(o, str):
            return o
        if isinstance(o, int):
            return o
        if isinstance(o, float):
            if math.isfinite(o):
                return o
            count += 1
            return None
        if isinstance(o, np.generic):
            return walk(o.item())
        if isinstance(o, np.ndarray):
            return walk(o.tolist())
        if isinstance(o, dict):
            return {(k if isinstance(k, str) else str(walk(k))): walk(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [walk(v) for v in o]
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON-serialisable: {type(o).__name__}")

    return walk(obj), count


def write_json(path: str | os.PathLike, obj: Any) -> int:
    """Write ``obj`` to ``path`` as strict JSON (indent 2, sorted keys, a final newline),
    atomically; values that are not finite are written as null. Returns how many were."""
    clean, count = finite_json(obj)
    text = json.dumps(clean, indent=2, sort_keys=True, allow_nan=False) + "\n"
    with atomic_path(path) as tmp, _writing(path):
        tmp.write_text(text, encoding="utf-8")
    return count
