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
a directory under the final name is whole.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import secrets
import shutil
from dataclasses import dataclass

from .._version import __version__
from ..datapath.config import N_TAPS, STAGES, TAP_OFFSET, Config
from ..datapath.fixed import Overflow, Quantization
from ..errors import IfprocError
from ..files import WriteError, signals_held
from .export import file_stem, hex_digits, write_hex_channels
from .reader import GoldenFile
from .schema import SAMPLE_STAGES, Identity, stage_identities

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "ifproc-testbench"
MANIFEST_VERSION = 1
NEFF_BITS = 64  # the n_eff field of a register-load word: absolute output sample indices < 2**53
INDEX_BITS = 32  # one entry of the packages' path and beam tables
PACKAGE = "ifproc_cfg_pkg"
# The package constants that may exceed 32 bits (rates up to 10**12 Hz, sample indices up to
# 2**53); every other one is below 2**31 by the configuration's validation.
WIDE_CONSTANTS = frozenset({"FS_IN_HZ", "FS_OUT_HZ", "START_SAMPLE"})
REG_KINDS = ("delay", "coeff")


# -- register-load words ---------------------------------------------------------------------------
def register_layouts(cfg: Config) -> dict[str, dict]:
    """The word layout of a delay and of a coefficient load.

    A load is one word, its fields concatenated most significant first, each in two's complement
    (signed) or plain binary of its register format: delay ``{n_eff, tau0, tau1}``, coefficient
    ``{n_eff, a0, a1, b0, b1}``, ``n_eff`` :data:`NEFF_BITS` wide.

    Parameters
    ----------
    cfg : Config
        The configuration (its register formats give the field widths).

    Returns
    -------
    dict of str to dict
        Per kind (``'delay'``, ``'coeff'``): ``bits`` (word width), ``hex_digits`` and
        ``fields``, a list, most significant first, of ``{name, lsb, bits, signed, format}``.
    """
    d, c = cfg.delay, cfg.coeff
    specs = {
        "delay": [
            ("n_eff", NEFF_BITS, False, f"u{NEFF_BITS}.0"),
            ("tau0", d.tau0_format.bits, False, d.tau0_format.describe()),
            ("tau1", d.tau1_format.bits, True, d.tau1_format.describe()),
        ],
        "coeff": [
            ("n_eff", NEFF_BITS, False, f"u{NEFF_BITS}.0"),
            ("a0", c.c0_format.bits, True, c.c0_format.describe()),
            ("a1", c.c1_format.bits, True, c.c1_format.describe()),
            ("b0", c.c0_format.bits, True, c.c0_format.describe()),
            ("b1", c.c1_format.bits, True, c.c1_format.describe()),
        ],
    }
    out = {}
    for kind, fields in specs.items():
        total = sum(f[1] for f in fields)
        lsb, listed = total, []
        for name, bits, signed, fmt in fields:
            lsb -= bits
            listed.append({"name": name, "lsb": lsb, "bits": bits, "signed": signed, "format": fmt})
        out[kind] = {"bits": total, "hex_digits": -(-total // 4), "fields": listed}
    return out


def pack_fields(layout: dict, values: dict[str, int]) -> int:
    """Pack one register load into its word (``ifproc.testbench.tbdir.unpack`` is the inverse).

    Parameters
    ----------
    layout : dict
        One kind of :func:`register_layouts`.
    values : dict of str to int
        Every field's integer code (``n`` may stand for ``n_eff``, as the golden file spells it).

    Returns
    -------
    int
        The unsigned word.
    """
    word = 0
    for f in layout["fields"]:
        v = values["n" if f["name"] == "n_eff" and "n_eff" not in values else f["name"]]
        word |= (v & ((1 << f["bits"]) - 1)) << f["lsb"]
    return word


# -- the configuration as data and as HDL packages --------------------------------------------------
def _point(cfg: Config, stage: str) -> dict:
    p = getattr(cfg.requant_points, stage)
    fmt = p.requant.format
    return {
        "frac_in": p.frac_in,
        "signed": fmt.signed,
        "bits": fmt.bits,
        "frac": fmt.frac,
        "format": fmt.describe(),
        "quantization": p.requant.quantization.name,
        "quantization_code": int(p.requant.quantization),
        "overflow": p.requant.overflow.name,
        "overflow_code": int(p.requant.overflow),
    }


def _topology_tables(cfg: Config) -> dict:
    topo = cfg.topology
    paths = [
        {
            "index": i,
            "antenna": a,
            "pol": topo.pols[p],
            "pol_index": p,
            "tuning": t,
            "beam": b,
            "stream": topo.stream_index(a, p, t),
            "beam_index": topo.beam_index(p, t, b),
            "selector": f"{a}/{topo.pols[p]}/{t}/{b}",
        }
        for i, (a, p, t, b) in enumerate(topo.paths)
    ]
    beams, first = [], 0
    for ident in stage_identities(cfg, "beam"):
        members = [q for q in paths if q["beam_index"] == ident.index]
        beams.append(
            {
                "index": ident.index,
                "pol": ident.pol,
                "tuning": ident.tuning,
                "beam": ident.beam,
                "first_path": first,
                "n_paths": len(members),
                "antennas": [q["antenna"] for q in members],
                "selector": ident.selector,
            }
        )
        first += len(members)
    streams = [
        {"index": i.index, "antenna": i.antenna, "pol": i.pol, "tuning": i.tuning, "selector": i.selector}
        for i in stage_identities(cfg, "adc")
    ]
    return {"streams": streams, "paths": paths, "beams": beams}


def config_json(cfg: Config, start_sample: int) -> dict:
    """The configuration as JSON data: the TOML structure plus what an RTL derives from it.

    Parameters
    ----------
    cfg : Config
        The configuration.
    start_sample : int
        The run's reset output sample n0 (docs/fixed-point.md section 2).

    Returns
    -------
    dict
        ``config`` (:meth:`Config.to_dict`), ``start_sample``, ``ratio`` (R_num, R_den),
        ``modes`` (the codes of every quantization and overflow mode, as in the packages),
        ``registers`` (the register formats), ``requant_points`` (per point: ``frac_in``,
        output format, modes and their codes), ``fir`` (phases, taps per phase, tap offset,
        tap format, the table) and the topology tables ``streams``, ``paths``, ``beams``.
    """
    r_num, r_den = cfg.rates.ratio
    d, c = cfg.delay, cfg.coeff
    return {
        "config": cfg.to_dict(),
        "start_sample": start_sample,
        "ratio": {"r_num": r_num, "r_den": r_den},
        "modes": {
            "quantization": {m.name: int(m) for m in Quantization},
            "overflow": {m.name: int(m) for m in Overflow},
        },
        "registers": {
            name: {"signed": f.signed, "bits": f.bits, "frac": f.frac, "format": f.describe()}
            for name, f in (
                ("tau0", d.tau0_format),
                ("tau1", d.tau1_format),
                ("a0_b0", c.c0_format),
                ("a1_b1", c.c1_format),
            )
        },
        "requant_points": {s: _point(cfg, s) for s in STAGES},
        "fir": {
            "n_phases": cfg.fir.n_phases,
            "n_taps": N_TAPS,
            "tap_offset": TAP_OFFSET,
            "tap_bits": cfg.fir.tap_bits,
            "tap_frac": cfg.fir.tap_frac,
            "table": [list(row) for row in cfg.fir_table],
        },
        **_topology_tables(cfg),
    }


def _constants(cfg: Config, start_sample: int) -> list[tuple[str, int, str]]:
    """(name, value, comment) of every scalar constant of the packages, in order."""
    r_num, r_den = cfg.rates.ratio
    topo, d, fir, c = cfg.topology, cfg.delay, cfg.fir, cfg.coeff
    lay = register_layouts(cfg)
    out = [
        (f"Q_{m.name}", int(m), "" if m else "quantization mode codes (docs/fixed-point.md section 1)")
        for m in Quantization
    ]
    out += [(f"O_{m.name}", int(m), "" if m else "overflow mode codes") for m in Overflow]
    out += [
        ("FS_IN_HZ", cfg.rates.fs_in_hz, "input (ADC) sample rate"),
        ("FS_OUT_HZ", cfg.rates.fs_out_hz, "output sample rate"),
        ("R_NUM", r_num, "fs_in / fs_out = R_NUM / R_DEN in lowest terms"),
        ("R_DEN", r_den, ""),
        ("COEFF_PERIOD", cfg.rates.coeff_period_samples, "output samples per coefficient epoch"),
        ("N_ANTENNAS", topo.n_antennas, ""),
        ("N_POLS", len(topo.pols), ""),
        ("N_TUNINGS", topo.n_tunings, ""),
        ("BEAMS_PER_TUNING", topo.beams_per_tuning, ""),
        ("N_STREAMS", topo.n_streams, "stream = (antenna * N_POLS + pol) * N_TUNINGS + tuning"),
        ("N_BEAMS", topo.n_beams, "beam = (pol * N_TUNINGS + tuning) * BEAMS_PER_TUNING + b"),
        ("N_PATHS", len(topo.paths), "paths grouped by beam, antennas increasing"),
        ("MAX_SUBSET", topo.max_subset, "antennas of the largest beam"),
        ("ADC_BITS", cfg.adc.bits, "ADC format s<ADC_BITS>.<ADC_FRAC>"),
        ("ADC_FRAC", cfg.adc.frac, ""),
        ("DELAY_INT_BITS", d.int_bits, ""),
        ("DELAY_FRAC_BITS", d.frac_bits, ""),
        ("DELAY_RATE_BITS", d.rate_bits, ""),
        ("DELAY_RATE_SHIFT", d.rate_shift, ""),
        ("TAU0_BITS", d.tau0_format.bits, f"tau0 {d.tau0_format.describe()}"),
        ("TAU1_BITS", d.tau1_format.bits, f"tau1 {d.tau1_format.describe()}"),
        ("FIR_N_PHASES", fir.n_phases, ""),
        ("FIR_N_TAPS", N_TAPS, ""),
        ("FIR_TAP_OFFSET", TAP_OFFSET, "tap k multiplies x[m - FIR_TAP_OFFSET + k]"),
        ("FIR_TAP_BITS", fir.tap_bits, f"taps s{fir.tap_bits}.{fir.tap_frac}"),
        ("FIR_TAP_FRAC", fir.tap_frac, ""),
        ("COEFF_REG_BITS", c.reg_bits, f"a0, b0 {c.c0_format.describe()}"),
        ("COEFF_REG_FRAC", c.reg_frac, ""),
        ("COEFF_SLOPE_BITS", c.slope_bits, f"a1, b1 {c.c1_format.describe()}"),
        ("COEFF_SLOPE_SHIFT", c.slope_shift, ""),
    ]
    for s in STAGES:
        p = _point(cfg, s)
        u = s.upper()
        out += [
            (
                f"{u}_FRAC_IN",
                p["frac_in"],
                f"requantization point {s}: {p['format']} {p['quantization']}/{p['overflow']}",
            ),
            (f"{u}_BITS", p["bits"], ""),
            (f"{u}_FRAC", p["frac"], ""),
            (f"{u}_QUANT", p["quantization_code"], f"Q_{p['quantization']}"),
            (f"{u}_OVF", p["overflow_code"], f"O_{p['overflow']}"),
        ]
    out += [("NEFF_BITS", NEFF_BITS, "register-load words: n_eff field width")]
    for kind in REG_KINDS:
        k = kind.upper()
        out.append((f"{k}_WORD_BITS", lay[kind]["bits"], "{" + ", ".join(f["name"] for f in lay[kind]["fields"]) + "}"))
        out += [(f"{k}_{f['name'].upper()}_LSB", f["lsb"], "") for f in lay[kind]["fields"]]
    out.append(("START_SAMPLE", start_sample, "the golden run's reset output sample n0"))
    return out


def _tables(cfg: Config) -> list[tuple[str, int, list[int], str]]:
    """(name, entry bits, entries, comment) of the packages' tables."""
    tops = _topology_tables(cfg)
    taps = [h for row in cfg.fir_table for h in row]
    return [
        ("PATH_STREAM", INDEX_BITS, [p["stream"] for p in tops["paths"]], "stream read by path p"),
        ("PATH_BEAM", INDEX_BITS, [p["beam_index"] for p in tops["paths"]], "beam of path p"),
        (
            "BEAM_FIRST_PATH",
            INDEX_BITS,
            [b["first_path"] for b in tops["beams"]] + [len(tops["paths"])],
            "beam j sums paths BEAM_FIRST_PATH[j] .. BEAM_FIRST_PATH[j+1]-1",
        ),
        ("FIR_TABLE", cfg.fir.tap_bits, taps, "tap k of phase p at entry p * FIR_N_TAPS + k, two's complement"),
    ]


def sv_package(cfg: Config, start_sample: int, source: str) -> str:
    """The configuration as a SystemVerilog package (``ifproc_cfg_pkg``) of localparams.

    Scalars are ``int`` localparams, but for :data:`WIDE_CONSTANTS` (``longint``: they may
    exceed 32 bits); each table is one packed ``logic`` vector whose entry
    ``i`` lies at bits ``[i * W +: W]`` (entry 0 in the least significant bits), W given by the
    table's ``<NAME>_W`` constant.

    Parameters
    ----------
    cfg : Config
        The configuration.
    start_sample : int
        The run's reset output sample n0.
    source : str
        What the package was made from, for its header comment.

    Returns
    -------
    str
        The package source (Icarus 11, Verilator 5 and the usual synthesis tools read it).
    """
    lines = [
        f"// {PACKAGE}: ifproc {__version__} configuration of {source}.",
        "// Generated by `ifproc export --format testbench`; docs/fixed-point.md defines every value.",
        f"package {PACKAGE};",
        "  /* verilator lint_off UNUSEDPARAM */  // a design uses what it needs of the configuration",
    ]
    for name, value, comment in _constants(cfg, start_sample):
        kind = "longint" if name in WIDE_CONSTANTS else "int"
        lines.append(f"  localparam {kind} {name} = {value};" + (f"  // {comment}" if comment else ""))
    for name, width, entries, comment in _tables(cfg):
        lines.append(f"  // {name}: {comment}")
        lines.append(f"  localparam int {name}_W = {width};")
        body = ",\n    ".join(f"{width}'h{v & ((1 << width) - 1):0{-(-width // 4)}x}" for v in reversed(entries))
        lines.append(f"  localparam logic [{len(entries) * width - 1}:0] {name} = {{\n    {body}\n  }};")
    lines.append("  /* verilator lint_on UNUSEDPARAM */")
    lines.append(f"endpackage : {PACKAGE}")
    return "\n".join(lines) + "\n"


def vhdl_package(cfg: Config, start_sample: int, source: str) -> str:
    """The configuration as a VHDL package (``ifproc_cfg_pkg``, VHDL-2008).

    Scalars are ``integer`` constants, but for :data:`WIDE_CONSTANTS` (``std_logic_vector(63
    downto 0)``: they may exceed 32 bits).  Tables are arrays of ``integer`` (``int_array_t``),
    indexed from 0.

    Parameters
    ----------
    cfg : Config
        The configuration.
    start_sample : int
        The run's reset output sample n0.
    source : str
        What the package was made from, for its header comment.

    Returns
    -------
    str
        The package source.
    """
    lines = [
        f"-- {PACKAGE}: ifproc {__version__} configuration of {source}.",
        "-- Generated by `ifproc export --format testbench`; docs/fixed-point.md defines every value.",
        "library ieee;",
        "use ieee.std_logic_1164.all;",
        "",
        f"package {PACKAGE} is",
        "  type int_array_t is array (natural range <>) of integer;",
    ]
    for name, value, comment in _constants(cfg, start_sample):
        tail = f"  -- {comment}" if comment else ""
        if name in WIDE_CONSTANTS:
            lines.append(f'  constant {name} : std_logic_vector(63 downto 0) := x"{value:016x}";{tail}')
        else:
            lines.append(f"  constant {name} : integer := {value};{tail}")
    for name, width, entries, comment in _tables(cfg):
        body = ",\n    ".join(f"{i} => {v}" for i, v in enumerate(entries))
        lines.append(f"  -- {name}: {comment}")
        lines.append(f"  constant {name}_W : integer := {width};")
        lines.append(f"  constant {name} : int_array_t(0 to {len(entries) - 1}) := (\n    {body}\n  );")
    lines.append(f"end package {PACKAGE};")
    return "\n".join(lines) + "\n"


# -- the directory ---------------------------------------------------------------------------------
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
        "file": os.path.basename(golden.path),
        "path": os.path.abspath(golden.path),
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
                header_lines=2,
                word_layout=f"{{{'a' if stage == 'coeff' else 'I'}[{info.bits - 1}:0], "
                f"{'b' if stage == 'coeff' else 'Q'}[{info.bits - 1}:0]}}",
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
                f"{pack_fields(lay, ld):0{lay['hex_digits']}x}\n" for ld in loads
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
        "saturation.json",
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
        "config/config.json",
        json.dumps(config_json(cfg, start), indent=1) + "\n",
        kind="config",
        format="json",
        holds="the configuration with its derived tables (config_json)",
    )
    w.text(
        "config/config.toml",
        golden.attachments["config.toml"].decode(),
        kind="config",
        format="toml",
        holds="the golden file's config.toml attachment, verbatim",
    )
    bits = cfg.fir.tap_bits
    digits = -(-bits // 4)
    taps = [h for row in cfg.fir_table for h in row]
    w.text(
        "config/fir_table.hex",
        f"// ifproc {__version__} FIR table of {src}: {cfg.fir.n_phases} phases x {N_TAPS} taps, "
        f"s{bits}.{cfg.fir.tap_frac} two's complement\n"
        f"// line (after these two) = phase * {N_TAPS} + k; tap k multiplies x[m - {TAP_OFFSET} + k]\n"
        + "".join(f"{h & ((1 << bits) - 1):0{digits}x}\n" for h in taps),
        kind="fir_table",
        format="hex",
        holds="the FIR table, one tap per word, address phase * 8 + k",
        words=len(taps),
        bits=bits,
        frac=cfg.fir.tap_frac,
        hex_digits=digits,
        header_lines=2,
    )


def _temporary_name(out_dir: str, what: str) -> str:
    """A name beside `out_dir` for its temporary (``.DIR.part-XXXXXXXX``) or its old copy."""
    parent = os.path.dirname(out_dir) or "."
    return os.path.join(parent, f".{os.path.basename(out_dir)}.{what}-{secrets.token_hex(4)}")


def _replace_dir(tmp: str, out_dir: str, force: bool) -> None:
    """Rename the finished `tmp` to `out_dir`; an existing `out_dir` goes only if empty or `force`."""
    if os.path.lexists(out_dir):
        if not os.path.isdir(out_dir) or os.path.islink(out_dir):
            raise IfprocError(f"--out {out_dir}: exists and is not a directory")
        if os.listdir(out_dir) and not force:
            raise IfprocError(f"--out {out_dir}: exists and is not empty (give --force to replace it)")
        old = _temporary_name(out_dir, "old")
        with signals_held():  # an interrupt between the renames would leave no directory, or the old one
            os.rename(out_dir, old)
            os.rename(tmp, out_dir)
            shutil.rmtree(old)
    else:
        os.rename(tmp, out_dir)


def write_testbench(golden: GoldenFile, out_dir: str, force: bool = False) -> TestbenchExport:
    """Write the testbench directory of a golden file (``ifproc export --format testbench``).

    Everything is written into a temporary directory beside `out_dir`, which is renamed to
    `out_dir` when complete: a directory under the final name is never half-written.

    Parameters
    ----------
    golden : GoldenFile
        The open golden file.
    out_dir : str
        The directory to create.  If it exists it must be empty, unless `force`.
    force : bool, optional
        Replace an existing, non-empty `out_dir` (default False).

    Returns
    -------
    TestbenchExport
        The directory, its manifest and the warnings to show (an INCOMPLETE golden file).

    Raises
    ------
    IfprocError
        If `out_dir` exists and is not an empty directory (without `force`), its parent cannot be
        written, or the golden file holds no output samples or cannot be read.
    """
    out_dir = os.path.normpath(out_dir)
    if os.path.isdir(out_dir) and os.listdir(out_dir) and not force:
        raise IfprocError(f"--out {out_dir}: exists and is not empty (give --force to replace it)")
    parent = os.path.dirname(out_dir) or "."
    tmp = _temporary_name(out_dir, "part")
    try:
        os.makedirs(parent, exist_ok=True)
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
        if not golden.complete:
            warnings.append(
                f"{golden.path} is INCOMPLETE (stop reason: {golden.stop_reason}): the testbench holds the "
                f"{ident['blocks']} recorded blocks only"
            )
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
        _replace_dir(tmp, out_dir, force)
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
