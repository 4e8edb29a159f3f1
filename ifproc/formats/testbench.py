"""The testbench directory (``ifproc export --format testbench``): everything an RTL testbench reads.

One command turns a golden file into a directory that an HDL simulation loads without touching
the MCAP file: the input and every recorded stage as ``$readmemh`` hex, the register loads of
every path as hex, CSV and JSON, the configuration as a SystemVerilog package, a VHDL package and
JSON, the FIR table as hex, and the saturation counters.  ``manifest.json`` lists every file with
what it holds, its word layout and counts, and the golden file's identity and completeness
(docs/rtl.md is the prose form).  Layout, relative to the directory::

    manifest.json                            this list (MANIFEST_FORMAT, version 1)
    config/ifproc_cfg_pkg.sv, .vhd           the configuration as packages
    config/config.json, config.toml          the same as data; the golden file's own TOML
    config/fir_table.hex                     tap k of phase p at line p * 8 + k
    samples/<stage>/<stem>.hex               one channel (stem as ifproc export names it)
    regs/<kind>/<kind>_a{A}_{POL}_t{T}_b{B}.hex, .csv, .json   one path's loads
    saturation.json, saturation.csv          the counters per point and path / beam

The directory is written under a temporary name beside `out_dir` and renamed when complete, so
a directory under the final name is whole.  An existing directory is replaced only with `force`,
and only if it is a testbench export that holds nothing its manifest does not list and not the
input golden file: a person's files are never removed.  :mod:`ifproc.formats.tbdir` holds the
format's facts (names, words, layouts) and its reader; :mod:`ifproc.formats.hdl` the
configuration packages.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import shutil
from dataclasses import dataclass

from .._version import __version__
from ..datapath.config import N_TAPS, STAGES, TAP_OFFSET, Config
from ..errors import IfprocError
from ..files import WriteError, replace_dir, temporary_name
from .export import file_stem, header_lines, incomplete_warning, write_hex_channels
from .hdl import PACKAGE, config_json, sv_package, vhdl_package
from .reader import GoldenFile
from .schema import SAMPLE_STAGES, Identity, stage_identities
from .tbdir import (
    CONFIG_JSON,
    CONFIG_TOML,
    MANIFEST,
    MANIFEST_FORMAT,
    MANIFEST_VERSION,
    REG_KINDS,
    SATURATION_FILE,
    component_names,
    export_listing,
    hex_digits,
    hex_word,
    pack_fields,
    register_layouts,
    word_digits,
)


@dataclass
class TestbenchExport:
    """What :func:`write_testbench` wrote.

    Attributes
    ----------
    out_dir : str
        The directory.
    manifest : dict
        The manifest (also written as ``out_dir/manifest.json``).
    warnings : list of str
        What the caller should tell a person (an INCOMPLETE golden file).
    """

    out_dir: str
    manifest: dict
    warnings: list[str]


def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _identity(ident: Identity) -> dict:
    return {
        "topic": ident.topic,
        "index": ident.index,
        "antenna": ident.antenna,
        "pol": ident.pol,
        "tuning": ident.tuning,
        "beam": ident.beam,
        "selector": ident.selector,
    }


class _Writer:
    """Files of one export, each recorded in the manifest as it is written."""

    def __init__(self, root: str):
        self.root = root
        self.files: list[dict] = []

    def path(self, rel: str) -> str:
        full = os.path.join(self.root, *rel.split("/"))
        os.makedirs(os.path.dirname(full), exist_ok=True)
        return full

    def text(self, rel: str, text: str, **entry) -> None:
        self.write(rel, text)
        self.add(rel, **entry)

    def write(self, rel: str, text: str) -> None:
        """Write the file `rel` (not listed in the manifest)."""
        path = self.path(rel)
        try:
            with open(path, "w") as f:
                f.write(text)
        except OSError as e:  # a failed write() names no file: say which
            raise WriteError(path, e.strerror) from None

    def add(self, rel: str, **entry) -> None:
        self.files.append({"path": rel, **entry})


def _golden_identity(golden: GoldenFile) -> dict:
    meta = golden.metadata.get("ifproc-golden", {})
    end = golden.metadata.get("ifproc-golden-end", {})
    return {
        "file": os.path.basename(golden.path),  # no directory: nothing of the build machine's paths
        "bytes": os.path.getsize(golden.path),
        "sha256": _sha256(golden.path),
        "format_version": meta.get("format_version"),
        "software": meta.get("software"),
        "seed": meta.get("seed"),
        "scenario": json.loads(meta.get("scenario", "{}") or "{}"),
        "stages": list(golden.stages),
        "complete": golden.complete,
        "stop_reason": golden.stop_reason,
        "blocks": int(end["blocks"]) if "blocks" in end else None,
        "input_samples_per_stream": int(end["input_samples_per_stream"]) if "input_samples_per_stream" in end else None,
        "output_samples": int(end["output_samples"]) if "output_samples" in end else None,
        "coverage": golden.coverage,
    }


def _start_sample(golden: GoldenFile) -> int:
    """The recorded reset sample n0, checked against where the output channels start."""
    beams = [c for c in golden.channels.values() if c.ident is not None and c.kind == "beam" and c.samples]
    if not beams:
        raise IfprocError(f"{golden.path}: holds no beam samples (stopped before its first block?): nothing to test")
    start = golden.start_sample
    if beams[0].first_sample != start:
        raise IfprocError(
            f"{golden.path}: {beams[0].topic} starts at sample {beams[0].first_sample}, the recorded "
            f"start_sample is {start}"
        )
    return start


def _sample_files(golden: GoldenFile, w: _Writer) -> None:
    for stage in golden.stages:
        idents = golden.select(stage)
        rel = {ident.topic: f"samples/{stage}/{file_stem(ident)}.hex" for ident in idents}
        counts = write_hex_channels(golden, {w.path(rel[i.topic]): i for i in idents})
        for ident in idents:
            info = golden.channels[ident.topic]
            words = counts[w.path(rel[ident.topic])]
            w.add(
                rel[ident.topic],
                kind="samples",
                format="hex",
                stage=stage,
                holds=f"{'ADC input' if stage == 'adc' else stage + ' output'} of {ident.describe()}",
                channel=_identity(ident),
                signed=True,
                bits=info.bits,
                frac=info.frac,
                requant=info.metadata.get("requant", ""),
                sample_index="input m" if stage == "adc" else "output n",
                first_sample=info.first_sample,
                words=words,
                hex_digits=hex_digits(info.bits),
                header_lines=len(header_lines(golden, ident, "//")),
                word_layout="{" + ", ".join(f"{c}[{info.bits - 1}:0]" for c in component_names(stage)) + "}",
            )


def _register_files(golden: GoldenFile, cfg: Config, w: _Writer, layouts: dict) -> dict[str, int]:
    path_ids = stage_identities(cfg, "fir")
    totals = {}
    for kind in REG_KINDS:
        lay = layouts[kind]
        names = [f["name"] for f in lay["fields"]]
        per_path: list[list[dict]] = [[] for _ in path_ids]
        for load in golden.register_loads(kind):
            per_path[load["path"]].append({"n_eff" if k == "n" else k: load[k] for k in ["n", *names[1:]]})
        totals[kind] = sum(map(len, per_path))
        for ident, loads in zip(path_ids, per_path):
            loads.sort(key=lambda ld: ld["n_eff"])
            stem = f"regs/{kind}/{kind}_a{ident.antenna}_{ident.pol}_t{ident.tuning}_b{ident.beam}"
            where = f"{kind} loads of {ident.describe()} (path index {ident.index})"
            layout_text = "{" + ", ".join(f"{f['name']}[{f['bits'] - 1}:0]" for f in lay["fields"]) + "}"
            head = [
                f"ifproc {__version__} export of {os.path.basename(golden.path)}: {where}, in n_eff order",
                f"{len(loads)} words of {lay['bits']} bits = {layout_text}; signed fields two's complement",
            ]
            common = {
                "kind": f"{kind}_loads",
                "path_index": ident.index,
                "channel": _identity(ident) | {"topic": f"/regs/{kind}" + ident.topic[len("/fir") :]},
                "holds": where,
                "words": len(loads),
            }
            hex_text = "".join(f"// {h}\n" for h in head) + "".join(
                f"{hex_word(pack_fields(lay, ld), lay['bits'])}\n" for ld in loads
            )
            w.text(stem + ".hex", hex_text, format="hex", hex_digits=lay["hex_digits"], header_lines=2, **common)
            buf = io.StringIO()
            buf.write("".join(f"# {h}\n" for h in head))
            writer = csv.writer(buf, lineterminator="\n")
            writer.writerow(names)
            writer.writerows([ld[n] for n in names] for ld in loads)
            w.text(stem + ".csv", buf.getvalue(), format="csv", header_lines=3, **common)
            doc = {"kind": kind, "path": _identity(ident), "layout": lay, "loads": loads}
            w.text(stem + ".json", json.dumps(doc, indent=1) + "\n", format="json", **common)
    return totals


def _saturation_files(golden: GoldenFile, cfg: Config, w: _Writer) -> None:
    end = golden.metadata.get("ifproc-golden-end", {})
    try:
        sat = json.loads(end.get("saturation", "{}") or "{}")
    except ValueError as e:
        raise IfprocError(f"{golden.path}: its saturation counters cannot be read ({e})") from None
    doc: dict = {
        "what": "saturation events per requantization point, per path (fir, coeff, product) or beam (beam), "
        "I and Q (a and b) counted separately, over the whole recorded run",
        "per_block": None,
        "per_block_note": "ifproc-golden 1 records the totals at the end of the run only",
        "totals": {},
    }
    rows = []
    for stage in STAGES:
        idents = stage_identities(cfg, "beam" if stage == "beam" else "fir")
        counts = sat.get(stage)
        if counts is None:
            continue
        if len(counts) != len(idents):
            raise IfprocError(
                f"{golden.path}: saturation counters of {stage}: {len(counts)} entries for {len(idents)} "
                f"{'beams' if stage == 'beam' else 'paths'}"
            )
        doc["totals"][stage] = [
            {"index": i.index, "selector": i.selector, "count": int(n)} for i, n in zip(idents, counts)
        ]
        rows += [(stage, i.index, i.selector, int(n)) for i, n in zip(idents, counts)]
    w.text(
        SATURATION_FILE,
        json.dumps(doc, indent=1) + "\n",
        kind="saturation",
        format="json",
        holds="saturation counters per point and path/beam (totals)",
        words=len(rows),
    )
    buf = io.StringIO()
    buf.write("# saturation events per requantization point and path (fir, coeff, product) or beam (beam): totals\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["stage", "index", "selector", "count"])
    writer.writerows(rows)
    w.text(
        "saturation.csv",
        buf.getvalue(),
        kind="saturation",
        format="csv",
        holds="the same as saturation.json",
        words=len(rows),
        header_lines=2,
    )


def _config_files(golden: GoldenFile, cfg: Config, start: int, w: _Writer) -> None:
    src = os.path.basename(golden.path)
    w.text(
        f"config/{PACKAGE}.sv",
        sv_package(cfg, start, src),
        kind="config",
        format="systemverilog",
        holds=f"package {PACKAGE}: formats, modes (codes Q_*, O_*), rates, topology tables, FIR table",
    )
    w.text(
        f"config/{PACKAGE}.vhd",
        vhdl_package(cfg, start, src),
        kind="config",
        format="vhdl",
        holds=f"package {PACKAGE} (VHDL-2008): the same constants and tables",
    )
    w.text(
        CONFIG_JSON,
        json.dumps(config_json(cfg, start), indent=1) + "\n",
        kind="config",
        format="json",
        holds="the configuration with its derived tables (config_json)",
    )
    w.text(
        CONFIG_TOML,
        golden.attachments["config.toml"].decode(),
        kind="config",
        format="toml",
        holds="the golden file's config.toml attachment, verbatim",
    )
    bits = cfg.fir.tap_bits
    taps = [h for row in cfg.fir_table for h in row]
    w.text(
        "config/fir_table.hex",
        f"// ifproc {__version__} FIR table of {src}: {cfg.fir.n_phases} phases x {N_TAPS} taps, "
        f"s{bits}.{cfg.fir.tap_frac} two's complement\n"
        f"// line (after these two) = phase * {N_TAPS} + k; tap k multiplies x[m - {TAP_OFFSET} + k]\n"
        + "".join(f"{hex_word(h, bits)}\n" for h in taps),
        kind="fir_table",
        format="hex",
        holds="the FIR table, one tap per word, address phase * 8 + k",
        words=len(taps),
        bits=bits,
        frac=cfg.fir.tap_frac,
        hex_digits=word_digits(bits),
        header_lines=2,
    )


def _entries(root: str) -> list[str]:
    """Every file and directory under `root`, relative and ``/``-separated, in sorted walk order."""
    out = []
    for d, dirs, files in os.walk(root):
        dirs.sort()
        rel = os.path.relpath(d, root).replace(os.sep, "/")
        out += [n if rel == "." else f"{rel}/{n}" for n in dirs + sorted(files)]
    return out


def _some(names: list[str]) -> str:
    """The first few of `names` and their count, for a one-line message."""
    more = ", ..." if len(names) > 3 else ""
    return f"{len(names)} entr{'y' if len(names) == 1 else 'ies'}: {', '.join(names[:3])}{more}"


def _check_out_dir(out_dir: str, golden_path: str, force: bool) -> None:
    """Refuse an `out_dir` this export may not create or replace: a file, a missing parent, the
    directory of the input, a non-empty one without `force`, and with it anything but a testbench
    export that holds only what its manifest lists."""
    if os.path.lexists(out_dir) and (not os.path.isdir(out_dir) or os.path.islink(out_dir)):
        raise IfprocError(f"--out {out_dir}: exists and is not a directory")
    parent = os.path.dirname(out_dir) or "."
    if not os.path.isdir(parent):
        raise IfprocError(f"--out {out_dir}: the directory {parent} does not exist")
    if not os.path.isdir(out_dir) or not os.listdir(out_dir):
        return
    inside = os.path.realpath(golden_path)
    if os.path.commonpath([inside, os.path.realpath(out_dir)]) == os.path.realpath(out_dir):
        raise IfprocError(f"--out {out_dir}: holds the golden file {golden_path}, the input; give another directory")
    if not force:
        raise IfprocError(f"--out {out_dir}: exists and is not empty (give --force to replace it)")
    listed = export_listing(out_dir)
    if listed is None:
        raise IfprocError(
            f"--out {out_dir}: not a testbench export (no {MANIFEST} of {MANIFEST_FORMAT}); it holds "
            f"{_some(sorted(os.listdir(out_dir)))}; --force replaces only an export"
        )
    foreign = [e for e in _entries(out_dir) if e not in listed]
    if foreign:
        raise IfprocError(
            f"--out {out_dir}: holds what its {MANIFEST} does not list, {_some(foreign)}; --force replaces "
            "only an export's own files"
        )


def write_testbench(golden: GoldenFile, out_dir: str, force: bool = False) -> TestbenchExport:
    """Write the testbench directory of a golden file (``ifproc export --format testbench``).

    Everything is written into a temporary directory beside `out_dir`, which is renamed to
    `out_dir` when complete: a directory under the final name is never half-written.  Two
    exports to one `out_dir` at once leave the whole directory of the one that finished last
    (with `force`; without it the second is refused, as the first made `out_dir`).

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    out_dir : str
        The directory to create, in an existing directory.  If it exists it must be empty,
        unless `force`.
    force : bool, optional
        Replace an existing, non-empty `out_dir` (default False), if it is a testbench export
        holding only the files its manifest lists, and not the golden file.

    Returns
    -------
    TestbenchExport
        The directory, its manifest and the warnings to show (an INCOMPLETE golden file).

    Raises
    ------
    IfprocError
        If `out_dir` exists and is not an empty directory (without `force`; with it, if it is not
        such an export), holds the golden file, its parent is missing or cannot be written, or
        the golden file holds no output samples or cannot be read.  The message names what
        `out_dir` holds.
    """
    out_dir = os.path.normpath(out_dir)
    _check_out_dir(out_dir, golden.path, force)  # before any work
    parent = os.path.dirname(out_dir) or "."
    tmp = temporary_name(out_dir)
    try:
        os.mkdir(tmp)
    except OSError as e:
        raise IfprocError(f"--out {out_dir}: cannot write in {parent} ({e.strerror})") from None
    except BaseException:  # an interrupt as it was made
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    try:
        cfg = golden.config
        start = _start_sample(golden)
        layouts = register_layouts(cfg)
        w = _Writer(tmp)
        _config_files(golden, cfg, start, w)
        _sample_files(golden, w)
        reg_totals = _register_files(golden, cfg, w, layouts)
        _saturation_files(golden, cfg, w)
        ident = _golden_identity(golden)
        warnings = []
        warning = incomplete_warning(golden, "the testbench holds")
        if warning:
            warnings.append(warning)
        channels = [c for c in golden.channels.values() if c.ident is not None]
        counts = {
            "streams": cfg.topology.n_streams,
            "paths": len(cfg.topology.paths),
            "beams": cfg.topology.n_beams,
            "input_samples_per_stream": max((c.samples for c in channels if c.kind == "adc"), default=0),
            "first_input_sample": next((c.first_sample for c in channels if c.kind == "adc"), None),
            "output_samples": max(c.samples for c in channels if c.kind == "beam"),
            "first_output_sample": start,
            "delay_loads": reg_totals["delay"],
            "coeff_loads": reg_totals["coeff"],
        }
        manifest = {
            "format": MANIFEST_FORMAT,
            "version": MANIFEST_VERSION,
            "software": f"ifproc {__version__}",
            "complete": golden.complete,
            "warnings": warnings,
            "golden": ident,
            "start_sample": start,
            "stages": [s for s in SAMPLE_STAGES if s in golden.stages],
            "counts": counts,
            "package": PACKAGE,
            "word_layouts": {
                "samples": "one word per line: {I[B-1:0], Q[B-1:0]} ({a, b} for stage coeff), each B-bit two's "
                "complement, ceil(2B/4) hex digits; line k after the header is sample first_sample + k",
                **layouts,
                "fir_table": f"one tap per line, s{cfg.fir.tap_bits}.{cfg.fir.tap_frac} two's complement, "
                f"line phase * {N_TAPS} + k",
            },
            "files": w.files,
        }
        w.write(MANIFEST, json.dumps(manifest, indent=1) + "\n")
        replace_dir(tmp, out_dir, lambda: _check_out_dir(out_dir, golden.path, force))  # as out_dir is now
    except WriteError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        rel = os.path.relpath(e.path, tmp)
        raise IfprocError(f"--out {out_dir}: cannot write {rel} ({e.reason}); nothing was written") from None
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise IfprocError(f"--out {out_dir}: cannot write ({e.strerror}: {e.filename})") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return TestbenchExport(out_dir, manifest, warnings)
