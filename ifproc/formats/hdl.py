"""The configuration as an RTL reads it: SystemVerilog and VHDL packages and their JSON twin.

``ifproc export --format testbench`` writes them to ``config/`` of the testbench directory
(:mod:`ifproc.formats.testbench`): ``ifproc_cfg_pkg.sv`` (:func:`sv_package`),
``ifproc_cfg_pkg.vhd`` (:func:`vhdl_package`) and ``config.json`` (:func:`config_json`), the same
constants and tables; docs/rtl.md lists them and docs/fixed-point.md defines every value.
"""

from __future__ import annotations

from .._version import __version__
from ..datapath.config import N_TAPS, STAGES, TAP_OFFSET, Config
from ..datapath.fixed import Overflow, Quantization
from .schema import stage_identities
from .tbdir import NEFF_BITS, REG_KINDS, hex_word, register_layouts

INDEX_BITS = 32  # one entry of the packages' path and beam tables
PACKAGE = "ifproc_cfg_pkg"
# The package constants that may exceed 32 bits (rates up to 10**12 Hz, sample indices up to
# 2**53); every other one is below 2**31 by the configuration's validation.
WIDE_CONSTANTS = frozenset({"FS_IN_HZ", "FS_OUT_HZ", "START_SAMPLE"})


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
    # The one numbering of the modes (ifproc.Quantization, ifproc.Overflow): an RTL compares the
    # <POINT>_QUANT / _OVF constants with these names, never with literals.
    out = [
        (f"Q_{m.name}", int(m), "" if m else "quantization mode codes (docs/fixed-point.md section 1): compare by name")
        for m in Quantization
    ]
    out += [(f"O_{m.name}", int(m), "" if m else "overflow mode codes: compare by name") for m in Overflow]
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
        body = ",\n    ".join(f"{width}'h{hex_word(v, width)}" for v in reversed(entries))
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
