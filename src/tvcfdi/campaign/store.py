"""The campaign store: one Zarr hierarchy, written through xarray one chunk at a time.

Layout::

    STORE/zarr.json              root group; attrs: the definition (``campaign``), the hashes
                                 of its input files (``inputs``), the tvcfdi version
    STORE/chunks/zarr.json       group of the finished chunks
    STORE/chunks/c00000010/      the runs 10.. of the chunk that starts at run 10 (a Dataset)
    STORE/.tmp/                  chunks being written

A chunk is written complete into ``.tmp``, synced to disk, and then renamed into ``chunks/``
(one atomic ``rename`` on a local or POSIX file system): a chunk under ``chunks/`` is whole,
and one killed mid-write leaves only a directory in ``.tmp``, removed on the next open.
Resuming computes the chunks that ``chunks/`` lacks.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any

from tvcfdi.errors import InputError, Problem

__all__ = ["chunk_starts", "completed", "differences", "load", "open_store", "write_chunk"]

FORMAT = 1


def chunk_starts(runs: int, chunk_size: int) -> list[tuple[int, int]]:
    """``(first run, count)`` of each chunk."""
    return [(s, min(chunk_size, runs - s)) for s in range(0, runs, chunk_size)]


def differences(old: Any, new: Any, where: str = "") -> list[str]:
    """The fields that differ between two plain-data definitions, as ``field: old -> new``."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new), key=str):
            out += differences(old.get(k), new.get(k), f"{where}.{k}" if where else str(k))
        return out
    return [] if old == new else [f"{where or '<root>'}: {old!r} -> {new!r}"]


def _error(path: Path, rule: str) -> InputError:
    return InputError(str(path), [Problem("", None, rule)], what="campaign store")


def open_store(path: str | os.PathLike[str], definition: dict[str, Any],
               inputs: dict[str, Any] | None = None) -> Path:
    """Create the store, or check that an existing one holds the same definition and the
    same ``inputs`` (content hashes of the files the definition names).

    Raises
    ------
    tvcfdi.errors.InputError
        If the path is a file, is not writable, is a directory that is not a campaign store
        and not empty, or holds a campaign with another definition (what differs is named).
    """
    import zarr

    root = Path(path)
    if root.exists() and not root.is_dir():
        raise _error(root, "is a file; give a directory for the campaign store")
    meta = root / "zarr.json"
    if root.is_dir() and meta.exists():
        try:
            attrs = json.loads(meta.read_text())["attributes"]
            stored = attrs["campaign"]
        except (ValueError, KeyError):
            raise _error(root, "is a Zarr store but not a tvcfdi campaign store") from None
        diff = differences(stored, definition) + differences(
            attrs.get("inputs", {}), inputs or {}, "inputs")
        if diff and _grows(stored, definition, diff):
            # more runs of the same campaign: the stored chunks are the first ones of the new
            # layout (draws depend on (seed, run) alone), so record the new count and go on
            attrs = {**attrs, "campaign": definition}
            data = json.loads(meta.read_text())
            data["attributes"] = attrs
            tmp = root / f".zarr.json-{uuid.uuid4().hex}"
            tmp.write_text(json.dumps(data, indent=2))
            os.replace(tmp, meta)
            diff = []
        if diff and any(d.startswith("inputs.simulator") for d in diff):
            raise _error(root, "was written by another revision of the simulator ("
                         + "; ".join(diff) + "): its runs would not match this one's, so "
                         "it cannot be resumed; give a new --store")
        if diff:
            raise _error(root, "holds a campaign with another definition or input files ("
                         + "; ".join(diff) + "); give a new --store, or rerun the stored "
                         "definition to resume it")
        if not os.access(root, os.W_OK):
            raise _error(root, "is not writable")
        shutil.rmtree(root / ".tmp", ignore_errors=True)
        return root
    if root.is_dir() and any(root.iterdir()):
        raise _error(root, "is a non-empty directory that is not a campaign store")
    try:
        root.mkdir(parents=True, exist_ok=True)
        # the definition first (the root's zarr.json is what marks a store), written atomically
        tmp = root / f".init-{uuid.uuid4().hex}"
        from tvcfdi import __version__

        zarr.open_group(tmp, mode="w", attributes={
            "campaign": definition, "inputs": inputs or {}, "format": FORMAT,
            "tvcfdi_version": __version__})
        zarr.open_group(tmp / "chunks", mode="w")
        for item in tmp.iterdir():
            os.replace(item, root / item.name)
        tmp.rmdir()
    except OSError as error:
        raise _error(root, f"cannot be written ({error.strerror or error})") from None
    return root


def _grows(stored: dict[str, Any], new: dict[str, Any], diff: list[str]) -> bool:
    """Whether ``new`` only adds runs to ``stored`` whose chunks all stay as they are (the
    stored count is a whole number of chunks)."""
    return (len(diff) == 1 and diff[0].startswith("runs: ") and new["runs"] > stored["runs"]
            and stored["runs"] % stored["chunk_size"] == 0)


def _name(start: int) -> str:
    return f"c{start:08d}"


def completed(root: Path) -> set[int]:
    """First runs of the chunks that are in the store."""
    base = Path(root) / "chunks"
    return {int(p.name[1:]) for p in base.iterdir() if p.is_dir() and p.name.startswith("c")
            and (p / "zarr.json").exists()} if base.is_dir() else set()


def write_chunk(root: Path, start: int, ds: Any) -> None:
    """Write a chunk's Dataset atomically (into ``.tmp``, then rename into ``chunks/``)."""
    root = Path(root)
    (root / ".tmp").mkdir(exist_ok=True)
    tmp = root / ".tmp" / f"{_name(start)}-{uuid.uuid4().hex}"
    ds.to_zarr(tmp, mode="w", consolidated=False)
    _sync_tree(tmp)  # the data on disk before the rename makes the chunk visible
    target = root / "chunks" / _name(start)
    if target.exists():  # another driver finished it first: results are identical
        shutil.rmtree(tmp)
        return
    os.rename(tmp, target)
    _sync_dir(target.parent)


def _sync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # a platform without directory handles (Windows)
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _sync_tree(path: Path) -> None:
    for folder, _, files in os.walk(path):
        for name in files:
            with open(os.path.join(folder, name), "rb") as handle:
                os.fsync(handle.fileno())
        _sync_dir(Path(folder))


def load(path: str | os.PathLike[str]) -> Any:
    """Every finished chunk, concatenated along ``run`` (sorted); attrs: the definition."""
    import xarray as xr

    root = Path(path)
    if not (root / "zarr.json").is_file():
        raise _error(root, "is not a campaign store (no zarr.json)")
    attrs = json.loads((root / "zarr.json").read_text()).get("attributes", {})
    if "campaign" not in attrs:
        raise _error(root, "is a Zarr store but not a tvcfdi campaign store")
    starts = sorted(completed(root))
    if not starts:
        raise _error(root, "holds no finished chunk yet")
    parts = [xr.open_zarr(root, group=f"chunks/{_name(s)}", consolidated=False)
             for s in starts]
    ds = xr.concat(parts, dim="run", data_vars="minimal", coords="minimal", compat="override",
                   join="override") if len(parts) > 1 else parts[0]
    ds = ds.assign_coords(residual=ds.attrs["residuals"].split(","),
                          parameter=ds.attrs["parameters"].split(","))
    ds.attrs["campaign"] = json.dumps(attrs["campaign"])
    return ds.load()
