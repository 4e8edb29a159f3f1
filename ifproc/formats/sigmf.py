"""SigMF exports of one channel: the ``.sigmf-meta`` / ``.sigmf-data`` pair, or one ``.sigmf`` archive.

The data are the channel's integer codes, I and Q interleaved, in the smallest SigMF complex
integer type that holds them (:data:`SIGMF_TYPES`), little-endian on any host.  The metadata
follows SigMF :data:`SIGMF_VERSION` (what the ``sigmf`` package 1.14 writes and validates) and
carries the fixed-point format in the ``ifproc`` extension: ``ifproc:bits``,
``ifproc:frac_bits`` and ``ifproc:scale`` = 2^-frac_bits, so that a code read as an integer
(``SigMFFile.read_samples(autoscale=False)``) times ``ifproc:scale`` is the value.  The archive
is the SigMF archive: an uncompressed POSIX (pax) tar holding ``STEM/STEM.sigmf-meta`` and
``STEM/STEM.sigmf-data``.  Read both forms with the ``sigmf`` package (``sigmf.fromfile``).
"""

from __future__ import annotations

import array
import io
import json
import os
import sys
import tarfile
from collections.abc import Iterator

from .._version import __version__
from ..errors import IfprocError
from ..files import OutputSet, member_of
from .reader import GoldenFile
from .schema import Identity, container_bytes, time_ns, utc_text

SIGMF_VERSION = "1.2.6"  # core:version
SIGMF_TYPES = {1: "ci8", 2: "ci16_le", 4: "ci32_le"}
EXTENSION_VERSION = "2.0.0"  # the ifproc extension's fields (docs/mcap.md, "Exports")
_TYPECODES = {1: "b", 2: "h", 4: "i"}


def sigmf_meta(golden: GoldenFile, ident: Identity) -> dict:
    """The SigMF metadata of one channel's export (see the module docstring for the fields)."""
    info = golden.channels[ident.topic]
    bits, frac, first = info.bits, info.frac, info.first_sample
    rate = int(info.metadata["sample_rate_hz"])
    capture = {"core:sample_start": 0, "core:global_index": first}
    origin = golden.time_origin_ns
    if origin:  # a UTC time origin (LEO scenarios): the first sample's UTC, to the microsecond
        capture["core:datetime"] = utc_text(origin + time_ns(first, rate))
    meta = {
        "global": {
            "core:datatype": SIGMF_TYPES[container_bytes(bits)],
            "core:sample_rate": float(rate),
            "core:version": SIGMF_VERSION,
            "core:recorder": f"ifproc {__version__}",
            "core:description": f"{'ADC input' if ident.stage == 'adc' else ident.stage + ' output'}, "
            f"{ident.describe()}, from {os.path.basename(golden.path)}; "
            f"integer codes of s{bits}.{frac} (value = code * ifproc:scale = code * 2**-{frac})",
            "core:extensions": [{"name": "ifproc", "version": EXTENSION_VERSION, "optional": True}],
            "ifproc:stage": ident.stage,
            "ifproc:format": f"s{bits}.{frac}",
            "ifproc:bits": bits,
            "ifproc:frac_bits": frac,
            "ifproc:scale": 2.0**-frac,
            "ifproc:requant": info.metadata.get("requant", ""),
            "ifproc:selector": ident.selector,
        },
        "captures": [capture],
        "annotations": [],
    }
    if not golden.complete:
        meta["global"]["ifproc:incomplete"] = golden.stop_reason
    return meta


def _data_chunks(golden: GoldenFile, ident: Identity) -> Iterator[bytes]:
    """The .sigmf-data bytes, block by block."""
    width = container_bytes(golden.channels[ident.topic].bits)
    for blk in golden.blocks(ident):
        out = array.array(_TYPECODES[width], blk.values)
        if out.itemsize > 1 and sys.byteorder == "big":  # SigMF _le: little-endian on any host
            out.byteswap()
        yield out.tobytes()


class _ChunkReader(io.RawIOBase):
    """A generator of byte chunks as a readable stream (what tarfile copies a member from)."""

    def __init__(self, chunks: Iterator[bytes]):
        self._chunks = chunks
        self._rest = b""

    def readable(self) -> bool:
        return True

    def readinto(self, b) -> int:
        while not self._rest:
            self._rest = next(self._chunks, None)
            if self._rest is None:
                self._rest = b""
                return 0
        n = min(len(b), len(self._rest))
        b[:n] = self._rest[:n]
        self._rest = self._rest[n:]
        return n


def write_sigmf(
    golden: GoldenFile, ident: Identity, stem: str, outputs: OutputSet | None = None, archive: bool = False
) -> int:
    """Write one channel as a SigMF recording: ``STEM.sigmf-data`` and ``STEM.sigmf-meta``, or
    with `archive` the one file ``STEM.sigmf``.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    ident : Identity
        The channel, as ``golden.select`` returns it.
    stem : str
        The path of the files without their extensions (replaced if they exist).
    outputs : OutputSet, optional
        The set to stage the files in (its owner commits it); default: the files alone.
    archive : bool
        Write the SigMF archive (a tar of the pair under the directory ``basename(STEM)``).

    Returns
    -------
    int
        The number of complex samples written.

    Raises
    ------
    IfprocError
        If the channel holds no samples, or reading the golden file fails.
    ifproc.files.WriteError
        If the files cannot be written (a full disk): the message names it; the previous
        file stays.
    """
    info = golden.channels[ident.topic]
    if not info.samples:
        raise IfprocError(f"{golden.path}: {ident.topic} holds no samples")
    meta = (json.dumps(sigmf_meta(golden, ident), indent=2) + "\n").encode()
    with member_of(outputs) as staged:  # the pair, renamed together: never new data beside old metadata
        if archive:
            name = os.path.basename(stem)
            with (
                staged.open(stem + ".sigmf", "wb") as f,
                tarfile.open(fileobj=f, mode="w", format=tarfile.PAX_FORMAT) as tar,
            ):
                for member, size, stream in (
                    (f"{name}/{name}.sigmf-meta", len(meta), io.BytesIO(meta)),
                    (f"{name}/{name}.sigmf-data", 2 * info.samples * container_bytes(info.bits), None),
                ):
                    entry = tarfile.TarInfo(member)
                    entry.size, entry.mode = size, 0o644
                    tar.addfile(entry, stream or io.BufferedReader(_ChunkReader(_data_chunks(golden, ident))))
        else:
            with staged.open(stem + ".sigmf-data", "wb") as f:
                for chunk in _data_chunks(golden, ident):
                    f.write(chunk)
            with staged.open(stem + ".sigmf-meta", "wb") as f:
                f.write(meta)
    return info.samples
