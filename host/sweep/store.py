"""The sweep's files in its output directory: the resume log, the cached inputs, the cached references.

    OUT/points.jsonl                 one finished point per line (the resume log), each record signed
    OUT/points.damaged.jsonl         lines of the log found damaged on reading, moved here (Store.done)
    OUT/inputs/adc-KEY.npy, .json    the ADC input of one (scenario, antennas, seed, ADC format, code
                                     version): int8 or int16 codes (host.leo.simulate.adc_code_type),
                                     block-major (blocks, streams, BLOCK_IN, 2) so that
                                     the emulator's block is one contiguous piece of the file, the last
                                     block zero-padded; memory-mapped by every point
    OUT/inputs/ideal-KEY.npy, .json  per realization: the ideal coefficients on the metric's sample grid
                                     and the float model (neither depends on a point's widths or rate)
    OUT/refs/ref-KEY.npy, .json      the wide-width reference's beams over the window (beam SNR)

Every cache file is written under a temporary name and renamed into place, the ``.npy`` first and
its ``.json`` last: an entry is complete exactly when its ``.json`` exists, so an interrupted sweep
leaves no half entry that looks complete.  A lock file per entry keeps two workers (local or Dask,
on one shared filesystem) from computing the same entry twice; the second waits and reads.

A record of the resume log carries ``sig``, a hash of its content (:func:`sign`), which holds the
point's key (a digest of its inputs: values, configuration, scenario, antennas, realizations, code
version) and the code version.  On reading, every line is checked (UTF-8 JSON, the record's schema,
types and ranges, the hash): a damaged one (bytes that are not UTF-8, a missing field, a figure
edited after the fact, a line cut short by an interruption) is moved to ``points.damaged.jsonl``
and said, and its point computed again.  The hash guards against damage and edits, not against a
forger (it has no secret).

The input is read through a memory map; :meth:`MappedInput.release` drops the mapped pages from the
process's resident set (they stay in the page cache), so a point's RSS holds about one block of
input, not the run.  (Stream-major rows would not do: the page cache maps whole folios of a file
around a fault, up to megabytes, so one block's slice of every row would map most of the file.)
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import mmap
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from ifproc.errors import IfprocError
from ifproc.files import open_atomic

from .params import SweepError

DAMAGED_LOG = "points.damaged.jsonl"
MAX_DAMAGED_SAID = 5  # damaged lines said one by one; the rest in one line


def _sources(node, prefix: str) -> Iterator[tuple[str, object]]:
    for child in sorted(node.iterdir(), key=lambda c: c.name):
        name = f"{prefix}/{child.name}"
        if child.is_dir():
            if child.name != "__pycache__":
                yield from _sources(child, name)
        elif child.name.endswith((".py", ".toml", ".csv")):
            yield name, child


# What a sweep's inputs and figures are computed by: the datapath, the host modules of the LEO run, the
# sweep's measuring modules, and their data.  Not: how points are judged, reported or scheduled (judge,
# report, execute), the command line, the file formats, the tone and paper code.
CODE = ("ifproc/datapath", "host/model", "host/scenarios") + tuple(
    f"host/{m}.py"
    for m in ("leo/run", "leo/simulate", "scenario", "sweep/metrics", "sweep/params", "sweep/plan", "sweep/store")
)


@cache
def code_version() -> str:
    """``ifproc version + content hash of the code in CODE``: keys every cached result, so that a changed
    program never reuses the figures or inputs of another."""
    from importlib import resources

    from ifproc import __version__

    h = hashlib.sha256()
    for path in CODE:
        pkg, _, rest = path.partition("/")
        node = resources.files(pkg).joinpath(rest)
        for name, f in _sources(node, path) if node.is_dir() else [(path, node)]:
            h.update(name.encode())
            h.update(f.read_bytes())
    return f"{__version__}+{h.hexdigest()[:12]}"


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    import fcntl

    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _write_npy(path: Path, array) -> tuple[int, ...]:
    """Write `array` (or a :class:`Blocked` source, piece by piece) as .npy under a temporary name, then
    rename it into place; returns the stored shape.  Written through the file, not a map: the
    process's resident set does not grow by the file's size."""
    tmp = _tmp(path)
    shape = array.stored_shape if isinstance(array, Blocked) else array.shape
    try:
        with open(tmp, "wb") as f:
            np.lib.format.write_array_header_1_0(
                f, {"descr": np.lib.format.dtype_to_descr(array.dtype), "fortran_order": False, "shape": shape}
            )
            for piece in array.pieces() if isinstance(array, Blocked) else (np.ascontiguousarray(array),):
                f.write(memoryview(piece).cast("B"))
        os.replace(tmp, path)
    except OSError as e:
        raise SweepError(f"{path}: cannot write the cache entry ({e.strerror or e})") from None
    finally:
        tmp.unlink(missing_ok=True)
    return shape


@dataclass
class Blocked:
    """(streams, samples, 2) samples to be stored block-major, `block` samples a block (zero-padded)."""

    samples: np.ndarray
    block: int

    @property
    def dtype(self):
        return self.samples.dtype

    @property
    def stored_shape(self) -> tuple[int, ...]:
        n_s, n, two = self.samples.shape
        return (-(-n // self.block), n_s, self.block, two)

    def pieces(self) -> Iterator[np.ndarray]:
        for lo in range(0, self.samples.shape[1], self.block):
            piece = np.zeros(self.stored_shape[1:], self.dtype)
            part = self.samples[:, lo : lo + self.block]
            piece[:, : part.shape[1]] = part
            yield piece


class BlockedSamples:
    """A read-only (streams, n_in, 2) view of block-major samples (blocks, streams, block, 2): what
    host.leo.run.emulate slices, ``[:, lo:hi]``, is one block of the file when lo is on a block boundary."""

    def __init__(self, blocks: np.ndarray, n_in: int):
        self.blocks = blocks
        self.block = blocks.shape[2]
        self.shape = (blocks.shape[1], n_in, blocks.shape[3])
        self.dtype = blocks.dtype

    def __getitem__(self, key):
        rows, cols = key if isinstance(key, tuple) else (key, slice(None))
        if rows != slice(None) or not isinstance(cols, slice):
            raise IndexError("BlockedSamples takes [:, lo:hi] only")
        lo, hi, step = cols.indices(self.shape[1])
        if step == 1 and lo % self.block == 0 and hi - lo <= self.block:
            return self.blocks[lo // self.block, :, : max(hi - lo, 0)]
        b0, b1 = lo // self.block, -(-hi // self.block)
        whole = self.blocks[b0:b1].transpose(1, 0, 2, 3).reshape(self.shape[0], -1, self.shape[2])
        return whole[:, lo - b0 * self.block : hi - b0 * self.block : step]

    def __array__(self, dtype=None, copy=None):
        out = self[:, :]
        return out.astype(dtype) if dtype is not None else np.array(out)


def _write_json(path: Path, doc: dict) -> None:
    tmp = _tmp(path)
    try:
        tmp.write_text(json.dumps(doc, indent=1))
        os.replace(tmp, path)
    except OSError as e:
        raise SweepError(f"{path}: cannot write ({e.strerror or e})") from None
    finally:
        tmp.unlink(missing_ok=True)


@dataclass
class MappedInput:
    """A cached ADC input: ``samples`` (streams, samples, 2) ADC codes, read-only, memory-mapped block by block."""

    samples: BlockedSamples
    clips: int
    _map: mmap.mmap

    def release(self) -> None:
        """Drop the pages read so far from this process's resident set (Linux; elsewhere a no-op)."""
        if hasattr(mmap, "MADV_DONTNEED"):
            self._map.madvise(mmap.MADV_DONTNEED)


def _map_npy(path: Path) -> tuple[np.ndarray, mmap.mmap]:
    with open(path, "rb") as f:
        major, _ = np.lib.format.read_magic(f)
        read = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
        shape, fortran, dtype = read(f)
        offset = f.tell()
        mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    if fortran:
        raise SweepError(f"{path}: not a C-ordered array; delete it to recompute")
    arr = np.frombuffer(mm, dtype=dtype, count=int(np.prod(shape)), offset=offset).reshape(shape)
    return arr, mm


class Store:
    """The cache and resume files of one sweep output directory (module docstring)."""

    def __init__(self, out_dir: str | Path):
        self.out = Path(out_dir)

    def _entry(self, kind: str, key: str) -> tuple[Path, Path]:
        d = self.out / ("refs" if kind == "ref" else "inputs")
        return d / f"{kind}-{key}.npy", d / f"{kind}-{key}.json"

    def has(self, kind: str, key: str) -> bool:
        """Whether the entry is complete (its .json exists)."""
        return self._entry(kind, key)[1].exists()

    def get_or_make(self, kind: str, key: str, make: Callable[[], tuple[np.ndarray | Blocked, dict]]) -> None:
        """Make the entry unless it is complete: ``make()`` returns (array or :class:`Blocked`, metadata),
        both written atomically (the .json last)."""
        npy, meta = self._entry(kind, key)
        npy.parent.mkdir(parents=True, exist_ok=True)
        with _locked(npy.with_suffix(".lock")):
            if meta.exists():
                return
            array, doc = make()
            shape = _write_npy(npy, array)
            _write_json(meta, {**doc, "key": key, "shape": list(shape), "dtype": str(array.dtype)})

    def open(self, kind: str, key: str) -> tuple[np.ndarray, mmap.mmap, dict]:
        """A complete entry, memory-mapped; raises SweepError when it is missing or does not match its .json."""
        npy, meta = self._entry(kind, key)
        try:
            doc = json.loads(meta.read_text())
            arr, mm = _map_npy(npy)
        except (OSError, ValueError) as e:
            what = {"adc": "input", "ref": "reference"}.get(kind, kind)
            raise SweepError(
                f"{npy}: cached {what} unreadable ({e}); on a Dask cluster "
                "--out must be a directory every worker sees (a shared filesystem)"
            ) from None
        if list(arr.shape) != doc["shape"] or str(arr.dtype) != doc["dtype"]:
            raise SweepError(
                f"{npy}: shape {arr.shape} {arr.dtype} does not match {meta.name}; delete both to recompute"
            )
        return arr, mm, doc

    def open_input(self, key: str) -> MappedInput:
        """The cached ADC input `key`, memory-mapped."""
        arr, mm, doc = self.open("adc", key)
        return MappedInput(BlockedSamples(arr, int(doc["n_in"])), int(doc["clips"]), mm)

    def read_reference(self, key: str) -> np.ndarray:
        """The cached reference beams `key`, in memory."""
        arr, _, _ = self.open("ref", key)
        return np.array(arr)

    @property
    def log(self) -> Path:
        return self.out / "points.jsonl"

    def done(self, check: Callable[[dict], None] | None = None, warn: Callable[[str], None] | None = None):
        """Finished points by key (a later line wins), every line checked.

        Parameters
        ----------
        check : callable, optional
            ``check(record)`` raises an IfprocError naming the field when the record's schema,
            types or ranges are wrong (host.sweep.metrics.check_record).
        warn : callable, optional
            Told, one line each, of the damaged lines: those not UTF-8, not a JSON object with a
            ``key``, refused by `check`, or whose ``sig`` does not match their content.  They are
            moved to ``points.damaged.jsonl`` (the log is rewritten atomically without them), so
            that their points are computed again and said once.

        Returns
        -------
        dict of str to dict
            The records, by point key.
        """
        done, kept, damaged = {}, [], []
        raw = self.log.read_bytes() if self.log.exists() else b""
        for ln, line in enumerate(raw.splitlines(keepends=True), 1):
            if not line.strip():
                continue
            try:
                rec = _record(line, check)
            except IfprocError as e:
                damaged.append((ln, line, str(e)))
                continue
            done[rec["key"]] = rec
            kept.append(line if line.endswith(b"\n") else line + b"\n")
        if damaged:
            self._move_damaged(kept, damaged, warn)
        return done

    def _move_damaged(self, kept: list[bytes], damaged: list[tuple[int, bytes, str]], warn) -> None:
        """Append the damaged lines to DAMAGED_LOG, then rewrite the log with the others."""
        moved = self.out / DAMAGED_LOG
        try:
            with open(moved, "ab") as f:
                f.write(b"".join(line if line.endswith(b"\n") else line + b"\n" for _, line, _ in damaged))
                f.flush()
                os.fsync(f.fileno())
            with open_atomic(str(self.log), "wb") as f:
                f.write(b"".join(kept))
        except OSError as e:
            raise SweepError(f"{self.log}: cannot set its damaged lines aside ({e.strerror or e})") from None
        if warn is None:
            return
        for ln, _, why in damaged[:MAX_DAMAGED_SAID]:
            warn(f"{self.log}:{ln}: {why}; moved to {moved}, its point is computed again")
        if len(damaged) > MAX_DAMAGED_SAID:
            warn(f"{self.log}: {len(damaged) - MAX_DAMAGED_SAID} more damaged lines moved to {moved}")


def sign(record: dict) -> dict:
    """`record` with ``sig``, the hash of its content (module docstring), as the log stores it."""
    return {**record, "sig": _signature(record)}


def _signature(record: dict) -> str:
    body = json.dumps({k: v for k, v in record.items() if k != "sig"}, sort_keys=True)
    return hashlib.sha256(body.encode()).hexdigest()


def _record(line: bytes, check: Callable[[dict], None] | None) -> dict:
    """The record one line of the log holds; SweepError saying what is wrong with it."""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SweepError(f"not UTF-8 text (byte 0x{line[e.start]:02x})") from None
    try:
        rec = json.loads(text)
    except ValueError:
        raise SweepError("not a complete JSON record (cut short by an interruption?)") from None
    if not isinstance(rec, dict) or not isinstance(rec.get("key"), str):
        raise SweepError("not a point record (no 'key')")
    if check is not None:
        check(rec)
    if rec.get("sig") != _signature(rec):
        what = "no signature" if "sig" not in rec else "its signature does not match its content"
        raise SweepError(f"point {rec['key']}: {what} (edited, or written by another version)")
    return rec
