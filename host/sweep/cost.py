"""FPGA cost of a datapath configuration: multiplier blocks, block memory, register bits, host link.

:func:`cost` counts what one configuration (its widths, rates and topology, or a whole array given
by counts) needs on a :class:`Target`, the multiplier and memory primitives of one FPGA family;
the objective of a design optimizer and a figure to print for every candidate.  docs/cost.md has
the rules with hand-worked examples and the figures of the default design.

**Multipliers.**  A signed ``a x b``-bit product is tiled onto the target's multiplier modes: a
signed ``n``-bit operand on a port of ``p`` signed (``u`` unsigned) bits takes one piece if
``n <= p``, else a signed top piece of ``p`` bits and unsigned low pieces of ``u`` bits:
``1 + ceil((n - p) / u)`` (:func:`operand_pieces`).  The product takes ``pieces(a) * pieces(b)``
multipliers of a mode (half a block each where a block holds two), on the cheapest mode and
orientation, either operand on either port (:func:`multiplier_blocks`).  The DSP48E2 multiplier
is two's complement only, so its unsigned pieces are 26 and 17 bits (a zero-extended 27- and
18-bit operand, as UG579's wide multiplies split them, the partial products aligned by the 17-bit
cascade shift); Intel's ports take 18, 18 (18x19 mode) and 27, 27 (27x27 mode) unsigned bits.
Tiling adds its partial products in the blocks' adders and cascades; that logic is not counted.

**Products per path**, each output sample (docs/fixed-point.md sections 4-7; every path has its own
delay, FIR and coefficient, and every multiply runs at the output rate):

* FIR: ``2 * 8`` products ``tap_bits x adc.bits`` (8 taps, I and Q);
* coefficient, ``form="direct"`` only: ``a1 * t`` and ``b1 * t``, ``slope_bits x (t_bits + 1)``,
  ``t_bits`` = the bits of ``coeff_period_samples - 1`` (``t`` unsigned, one bit more as a signed
  operand); the accumulator form (``A += a1`` each sample; the reference RTL, rtl/ifproc_path.sv)
  has no multiply;
* delay, ``form="direct"`` only: ``tau1 * (n - n_eff)``, ``rate_bits x (dn_bits + 1)``, ``dn_bits``
  = the bits of ``delay_period_samples - 1`` (loads every period, as host.model.streams makes
  them); the accumulator form (the reference RTL's incremental resampler) has none.  The closed
  form's constant multiplies and divisions (by ``R_den``, ``n_phases``, ``2S``) are not counted;
* complex multiply: 4 products ``fir.out.bits x coeff.out.bits`` (the reference RTL), or with
  ``karatsuba=True`` 3: ``a * (y_I + y_Q)``, ``y_I * (b - a)``, ``y_Q * (a + b)``, each one bit
  wider on the summed side (the DSP48E2's pre-adder forms the sum).

**Sharing.**  Without it (the default) every product has its own multiplier.  With ``share=True``
a multiplier computes ``k = floor(clock_hz / fs_out_hz)`` products per output sample, within one
stage of one path: a stage with ``c`` products of one width takes ``ceil(c / k)`` tilings.

**Memory** is block RAM only (no LUT RAM), one read port per copy, so the widest (simple
dual-port) aspect counts: a depth x width memory takes ``ceil(depth / d) * ceil(width / w)``
blocks of the aspect ``(d, w)`` that needs fewest (:func:`memory_blocks`).  Per stream, each
copy serving one path (``k`` paths with sharing): the FIR table, ``n_phases`` rows of
``8 * tap_bits`` (all 8 taps of a phase in one read), and the input history, the
``2**int_bits + 9`` samples of ``2 * adc.bits`` that the windows of section 5 span, in 8 banks
interleaved by ``m mod 8`` so that a window's 8 samples are read at once.

**Register bits per path**: the active registers (tau0, tau1, a0, a1, b0, b1), one pending load
of each kind (its whole load word, n_eff included: a load takes effect at its n_eff, section 3,
so it waits beside the active one), and the running state: the delay accumulator
(``int_bits + frac_bits + rate_shift + 1``, section 9) and two coefficient accumulators
(``max(reg_bits - 1 + slope_shift, slope_bits - 1 + t_bits) + 2``, section 6), or in the direct
form the ``n - n_eff`` counter (``dn_bits``; ``t`` is one counter for every path).

**Host link**: every path takes a delay load each ``delay_period_samples`` and a coefficient load
each ``coeff_period_samples``; a load is one beat of the reference RTL's register port: kind (1
bit), path index (``ceil(log2 n_paths)`` bits) and the load word
(:func:`ifproc.formats.testbench.register_layouts`).  Each path has its own delay registers, so
its delay loads are its own even where the host gives an antenna's paths one delay.

**Beam sums**: per beam of ``n`` paths, ``2 (n - 1)`` fabric adders, each counted at the sum's full
width ``product.bits + ceil(log2 n)`` bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import NamedTuple

from ifproc.datapath.config import N_TAPS, STAGES, Config, Topology
from ifproc.errors import ConfigError, IfprocError, need_int, need_number
from ifproc.formats.testbench import register_layouts

FORMS = ("accumulator", "direct")
CLOCK_HZ = 412_000_000  # 4 x 103 MS/s: an assumed fabric clock (not a datasheet figure) on both families


class CostError(IfprocError):
    """A cost request that cannot be answered: the message names the argument and the value."""


# -- targets -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MultiplierMode:
    """One way a block multiplies: `per_block` independent signed ``x_bits x y_bits`` multipliers,
    whose ports take unsigned operands (the low pieces of a split one) of up to
    ``x_unsigned_bits`` and ``y_unsigned_bits``."""

    name: str
    x_bits: int
    y_bits: int
    x_unsigned_bits: int
    y_unsigned_bits: int
    per_block: int = 1


@dataclass(frozen=True)
class BlockMemory:
    """A block RAM primitive: `kbits` and its read-port aspects (depth, width); `per_tile` of them
    make the unit the vendor's tools count as `tile` (two BRAM18 are one BRAM36)."""

    name: str
    kbits: int
    aspects: tuple[tuple[int, int], ...]
    per_tile: int = 1
    tile: str = ""


@dataclass(frozen=True)
class Target:
    """The multiplier and memory primitives of one FPGA family, and the clock assumed for it.

    Parameters
    ----------
    name : str
        The name ``--target`` takes (:data:`TARGETS`).
    block : str
        What a multiplier block is called in the vendor's resource reports.
    modes : tuple of MultiplierMode
        The ways one block multiplies.
    memory : BlockMemory
        The block RAM primitive.
    clock_hz : int
        Default fabric clock of the datapath (the time-multiplexing factor's numerator).
    sources : str
        The vendor documents the figures are from.
    """

    name: str
    block: str
    modes: tuple[MultiplierMode, ...]
    memory: BlockMemory
    clock_hz: int
    sources: str


XILINX_DSP48E2 = Target(
    name="xilinx-dsp48e2",
    block="DSP48E2",
    modes=(MultiplierMode("27x18", 27, 18, 26, 17),),
    # BRAM18 (RAMB18E2): TDP 16Kx1 ... 1Kx18, SDP 512x36.  A BRAM36 (RAMB36E2: 32Kx1 ... 1Kx36,
    # SDP 512x72) is two BRAM18 stacked or side by side, so counting BRAM18 counts it exactly.
    memory=BlockMemory("BRAM18", 18, ((16384, 1), (8192, 2), (4096, 4), (2048, 9), (1024, 18), (512, 36)), 2, "BRAM36"),
    clock_hz=CLOCK_HZ,
    sources="AMD UG579 (UltraScale Architecture DSP Slice), UG573 (UltraScale Architecture Memory Resources)",
)
INTEL_AGILEX = Target(
    name="intel-agilex",
    block="DSP blocks",
    modes=(MultiplierMode("18x19", 18, 19, 18, 18, per_block=2), MultiplierMode("27x27", 27, 27, 27, 27)),
    memory=BlockMemory("M20K", 20, ((2048, 10), (1024, 20), (512, 40))),
    clock_hz=CLOCK_HZ,
    sources="Intel Agilex 7 and Stratix 10 Variable Precision DSP Blocks User Guides (UG-20213, UG-S10-DSP), "
    "Stratix 10 Embedded Memory User Guide (M20K)",
)
TARGETS = {t.name: t for t in (XILINX_DSP48E2, INTEL_AGILEX)}


def get_target(name: str) -> Target:
    """The :data:`TARGETS` entry called `name` (CostError names the known ones)."""
    if name not in TARGETS:
        raise CostError(f"is not a known target (one of {', '.join(sorted(TARGETS))})", field="target", value=name)
    return TARGETS[name]


# -- the rules -------------------------------------------------------------------------------------
def operand_pieces(bits: int, signed_bits: int, unsigned_bits: int) -> int:
    """Pieces of a signed `bits`-bit operand on a port of `signed_bits` signed bits that takes
    `unsigned_bits` unsigned: one if it fits, else a signed top piece and unsigned low pieces."""
    if bits <= signed_bits:
        return 1
    return 1 + -(-(bits - signed_bits) // unsigned_bits)


class Tiling(NamedTuple):
    """How one product is tiled: `blocks` (a fraction where a block holds several multipliers),
    the mode's name and the pieces of the product's first and second operand."""

    blocks: Fraction
    mode: str
    pieces: tuple[int, int]


def multiplier_blocks(a_bits: int, b_bits: int, target: Target) -> Tiling:
    """The cheapest tiling of a signed ``a_bits x b_bits`` product on `target`'s modes, either
    operand on either port (ties: the first mode listed, `a` on port x)."""
    best = None
    for m in target.modes:
        for pa, pb in (
            (operand_pieces(a_bits, m.x_bits, m.x_unsigned_bits), operand_pieces(b_bits, m.y_bits, m.y_unsigned_bits)),
            (operand_pieces(a_bits, m.y_bits, m.y_unsigned_bits), operand_pieces(b_bits, m.x_bits, m.x_unsigned_bits)),
        ):
            t = Tiling(Fraction(pa * pb, m.per_block), m.name, (pa, pb))
            if best is None or t.blocks < best.blocks:
                best = t
    return best


class MemoryFit(NamedTuple):
    """Blocks of one memory and the aspect (depth, width) they use."""

    blocks: int
    aspect: tuple[int, int]


def memory_blocks(depth: int, width: int, memory: BlockMemory) -> MemoryFit:
    """Blocks of a `depth` x `width`-bit memory on the aspect of `memory` that needs fewest
    (ties: the first aspect listed)."""
    return min((MemoryFit(-(-depth // d) * -(-width // w), (d, w)) for d, w in memory.aspects), key=lambda f: f.blocks)


# -- the figures ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Product:
    """`count` products ``a_bits x b_bits`` of one stage per path and output sample, and the
    multipliers they take when each computes `share` of them."""

    stage: str
    what: str
    a_bits: int
    b_bits: int
    count: int
    tiling: Tiling
    share: int

    @property
    def blocks(self) -> Fraction:
        """Multiplier blocks per path."""
        return -(-self.count // self.share) * self.tiling.blocks


@dataclass(frozen=True)
class Memory:
    """One kind of block memory: a copy's `depth` x `width` bits in `banks`, its fit per bank, and
    copies for the stream with most paths and for the whole array."""

    what: str
    depth: int
    width: int
    banks: int
    fit: MemoryFit
    copies_per_stream: int
    copies: int

    @property
    def blocks_per_copy(self) -> int:
        return self.banks * self.fit.blocks

    @property
    def blocks_per_stream(self) -> int:
        return self.copies_per_stream * self.blocks_per_copy

    @property
    def blocks(self) -> int:
        return self.copies * self.blocks_per_copy


class Registers(NamedTuple):
    """Register bits of one path: active registers, pending loads, running state."""

    active: int
    pending: int
    state: int

    @property
    def total(self) -> int:
        return self.active + self.pending + self.state


class Link(NamedTuple):
    """Register loads over the host link: bits per load and loads per second, per path."""

    delay_load_bits: int
    delay_rate_hz: float
    coeff_load_bits: int
    coeff_rate_hz: float

    @property
    def delay_bps(self) -> float:
        return self.delay_load_bits * self.delay_rate_hz

    @property
    def coeff_bps(self) -> float:
        return self.coeff_load_bits * self.coeff_rate_hz

    @property
    def path_bps(self) -> float:
        return self.delay_bps + self.coeff_bps


@dataclass(frozen=True)
class Cost:
    """The cost of one configuration on one target: per path, per stream and for the whole array.

    Every path has the same widths, so the per-path figures hold for each; streams differ only in
    how many paths read them (beam subsets), and the per-stream figures are those of the stream
    with most.  :meth:`lines` prints it, :meth:`to_dict` gives it as plain data.
    """

    target: Target
    clock_hz: float
    fs_out_hz: int
    mux_factor: int  # floor(clock_hz / fs_out_hz): products one multiplier can compute per output sample
    share: bool
    form: str
    karatsuba: bool
    topology: Topology
    paths_per_stream: int  # of the stream with most
    products: tuple[Product, ...]
    memories: tuple[Memory, ...]
    registers: Registers
    link: Link
    beam_adder_bits: int

    @property
    def n_paths(self) -> int:
        return len(self.topology.paths)

    @property
    def blocks_per_path(self) -> Fraction:
        """Multiplier blocks of one path."""
        return sum((p.blocks for p in self.products), Fraction(0))

    @property
    def blocks(self) -> int:
        """Multiplier blocks of the array (a block's spare multipliers serve the next path)."""
        return math.ceil(self.blocks_per_path * self.n_paths)

    @property
    def memory_per_stream(self) -> int:
        return sum(m.blocks_per_stream for m in self.memories)

    @property
    def memory(self) -> int:
        """Memory blocks of the array."""
        return sum(m.blocks for m in self.memories)

    @property
    def register_bits(self) -> int:
        return self.registers.total * self.n_paths

    @property
    def link_bps(self) -> float:
        return self.link.path_bps * self.n_paths

    def lines(self) -> list[str]:
        """The cost as text: the assumptions, per path, per stream, the array."""
        t, topo, mem = self.target, self.topology, self.target.memory
        clock = f"{_num(self.clock_hz / 1e6)} MHz"
        mux = f"floor({clock} / {_num(self.fs_out_hz / 1e6)} MS/s) = {self.mux_factor}"
        ln = self.link
        out = [
            f"cost on {t.name} ({t.block}, {mem.name} of {mem.kbits} Kb) at {clock}",
            f"  {topo.n_antennas} antennas x {len(topo.pols)} pols x {topo.n_tunings} tunings x "
            f"{topo.beams_per_tuning} beams per tuning: {topo.n_streams} streams, {self.n_paths} paths, "
            f"{topo.n_beams} beams",
            f"  sharing: one multiplier per {self.mux_factor} products of a stage ({mux})"
            if self.share
            else f"  no sharing: one multiplier per product (time-multiplexing factor {mux} unused)",
            f"  {self.form} form; complex multiply of {'3 (Karatsuba)' if self.karatsuba else '4'} real products",
            "per path:",
        ]
        for p in self.products:
            tl = p.tiling
            out.append(
                f"  {p.stage:<7} {p.count:>2} x {p.a_bits:>2}x{p.b_bits:<2}  {p.what:<35} {_num(tl.blocks)} each "
                f"({tl.pieces[0]}x{tl.pieces[1]} of {tl.mode}): {_num(p.blocks)}"
            )
        r = self.registers
        out += [
            f"  multipliers {_num(self.blocks_per_path)} {t.block}",
            f"  registers {r.total} bits: active {r.active}, pending loads {r.pending}, state {r.state}",
            f"  host link {_num(ln.path_bps)} bit/s: delay loads of {ln.delay_load_bits} bits at "
            f"{_num(ln.delay_rate_hz)} Hz, coefficient loads of {ln.coeff_load_bits} bits at "
            f"{_num(ln.coeff_rate_hz)} Hz",
            f"per stream ({self.paths_per_stream} paths):",
        ]
        for m in self.memories:
            d, w = m.fit.aspect
            n = m.copies_per_stream
            banks = f" in {m.banks} banks of {-(-m.depth // m.banks)}" if m.banks > 1 else ""
            out.append(
                f"  {m.what} {m.depth} x {m.width} bits{banks}: {n} cop{'y' if n == 1 else 'ies'} x "
                + (f"{m.banks} banks x " if m.banks > 1 else "")
                + f"{m.fit.blocks} {mem.name} ({_aspect(d)}x{w}) = {m.blocks_per_stream}"
            )
        out += [
            f"  memory {self.memory_per_stream} {mem.name}{self._tiles(self.memory_per_stream)}",
            "array:",
            f"  multipliers {self.blocks} {t.block}",
            f"  memory {self.memory} {mem.name}{self._tiles(self.memory)}",
            f"  registers {self.register_bits} bits",
            f"  beam adders {self.beam_adder_bits} bits",
            f"  host link {_mbps(self.link_bps)} Mbit/s (delay {_mbps(ln.delay_bps * self.n_paths)}, coefficient "
            f"{_mbps(ln.coeff_bps * self.n_paths)})",
        ]
        return out

    def _tiles(self, blocks: int) -> str:
        mem = self.target.memory
        return f" ({-(-blocks // mem.per_tile)} {mem.tile})" if mem.per_tile > 1 else ""

    def to_dict(self) -> dict:
        """Plain data (JSON-friendly): the assumptions, per path, per stream, the array."""
        topo = self.topology
        return {
            "target": self.target.name,
            "sources": self.target.sources,
            "clock_hz": self.clock_hz,
            "mux_factor": self.mux_factor,
            "share": self.share,
            "form": self.form,
            "karatsuba": self.karatsuba,
            "topology": {
                "n_antennas": topo.n_antennas,
                "n_pols": len(topo.pols),
                "n_tunings": topo.n_tunings,
                "beams_per_tuning": topo.beams_per_tuning,
                "n_streams": topo.n_streams,
                "n_paths": self.n_paths,
                "n_beams": topo.n_beams,
            },
            "per_path": {
                "products": [
                    {
                        "stage": p.stage,
                        "what": p.what,
                        "bits": [p.a_bits, p.b_bits],
                        "count": p.count,
                        "blocks_each": float(p.tiling.blocks),
                        "mode": p.tiling.mode,
                        "pieces": list(p.tiling.pieces),
                        "blocks": float(p.blocks),
                    }
                    for p in self.products
                ],
                "multiplier_blocks": float(self.blocks_per_path),
                "register_bits": self.registers._asdict() | {"total": self.registers.total},
                "link": self.link._asdict() | {"bps": self.link.path_bps},
            },
            "per_stream": {
                "paths": self.paths_per_stream,
                "memories": [
                    {
                        "what": m.what,
                        "depth": m.depth,
                        "width": m.width,
                        "banks": m.banks,
                        "aspect": list(m.fit.aspect),
                        "blocks_per_bank": m.fit.blocks,
                        "copies": m.copies_per_stream,
                        "blocks": m.blocks_per_stream,
                    }
                    for m in self.memories
                ],
                "memory_blocks": self.memory_per_stream,
            },
            "array": {
                "multiplier_blocks": self.blocks,
                "memory_blocks": self.memory,
                "register_bits": self.register_bits,
                "beam_adder_bits": self.beam_adder_bits,
                "link_bps": self.link_bps,
            },
        }


def _num(x) -> str:
    """A figure as printed: an integer without a point, else to 4 significant digits."""
    x = float(x)
    return str(int(x)) if x == int(x) else f"{x:.4g}"


def _mbps(bps: float) -> str:
    return f"{bps / 1e6:.1f}"


def _aspect(depth: int) -> str:
    return f"{depth // 1024}K" if depth >= 1024 and depth % 1024 == 0 else str(depth)


# -- cost -------------------------------------------------------------------------------------------
def _topology(cfg: Config, n_antennas, n_pols, n_tunings, n_beams) -> Topology:
    """The configuration's topology, or one with every beam on every antenna where a count is given."""
    given = {"n_antennas": n_antennas, "n_pols": n_pols, "n_tunings": n_tunings, "n_beams": n_beams}
    topo = cfg.topology
    if all(v is None for v in given.values()):
        return topo
    n = {name: need_int(v, name, 1, error=CostError) for name, v in given.items() if v is not None}
    n_pols = need_int(n.get("n_pols", len(topo.pols)), "n_pols", 1, 2, error=CostError)
    n_tunings = n.get("n_tunings", topo.n_tunings)
    n_beams = n.get("n_beams", topo.n_tunings * topo.beams_per_tuning)
    if n_beams % n_tunings:
        raise CostError(f"beams per pol must be a multiple of n_tunings = {n_tunings}", field="n_beams", value=n_beams)
    pols = topo.pols if n_pols == len(topo.pols) else ("X", "Y")[:n_pols]
    out = Topology(n.get("n_antennas", topo.n_antennas), pols, n_tunings, n_beams // n_tunings)
    try:
        out.validate()
    except ConfigError as e:  # a count beyond the datapath's limits, named by the argument
        arg = {"topology.beams_per_tuning": "n_beams / n_tunings"}.get(e.field, e.field.removeprefix("topology."))
        raise e.renamed(arg, CostError) from None
    return out


def cost(
    cfg: Config,
    target: Target | str = XILINX_DSP48E2,
    *,
    n_antennas: int | None = None,
    n_pols: int | None = None,
    n_tunings: int | None = None,
    n_beams: int | None = None,
    clock_hz: float | None = None,
    share: bool = False,
    form: str = "accumulator",
    karatsuba: bool = False,
    delay_period_samples: int | None = None,
) -> Cost:
    """The FPGA cost of `cfg` on `target` (the rules: this module's docstring, docs/cost.md).

    Parameters
    ----------
    cfg : Config
        Widths, rates and (unless counts are given) the topology.
    target : Target or str
        A :class:`Target` or a name of :data:`TARGETS`.
    n_antennas, n_pols, n_tunings, n_beams : int, optional
        The whole array instead of `cfg`'s topology (``n_beams``: beams per pol, a multiple of
        `n_tunings`); where any is given every beam sums every antenna, the others as in `cfg`.
        The ATA-350: ``n_antennas=350`` (2 pols x 4 tunings x 4 beams per tuning by default).
    clock_hz : float, optional
        Fabric clock (default: the target's, :data:`CLOCK_HZ`); at least the input rate, so that
        the history takes one input sample per cycle.
    share : bool
        Time-multiplex each multiplier over ``floor(clock_hz / fs_out_hz)`` products (and each
        memory read port over as many paths); default one multiplier per product.
    form : str
        ``"accumulator"`` (the reference RTL: coefficient and delay by running sums) or
        ``"direct"`` (``a1 * t``, ``b1 * t``, ``tau1 * (n - n_eff)`` multiplied).
    karatsuba : bool
        The complex multiply with 3 real products instead of the reference RTL's 4.
    delay_period_samples : int, optional
        Output samples between a path's delay loads (default: ``rates.coeff_period_samples``).

    Raises
    ------
    CostError
        An unknown target, a count or clock out of range, an unknown form (the message names the
        argument and the value).
    """
    if isinstance(target, str):
        target = get_target(target)
    elif not isinstance(target, Target):
        raise CostError(
            f"is not a Target or a target name (one of {', '.join(sorted(TARGETS))})", field="target", value=target
        )
    if form not in FORMS:
        raise CostError(f"is not a form (one of {', '.join(FORMS)})", field="form", value=form)
    for name, flag in (("share", share), ("karatsuba", karatsuba)):
        if not isinstance(flag, bool):
            raise CostError("must be true or false", field=name, value=flag)
    topo = _topology(cfg, n_antennas, n_pols, n_tunings, n_beams)
    rates, d, c, fir = cfg.rates, cfg.delay, cfg.coeff, cfg.fir
    clock_hz = need_number(
        target.clock_hz if clock_hz is None else clock_hz, "clock_hz", rates.fs_in_hz, error=CostError
    )
    delay_period = need_int(
        rates.coeff_period_samples if delay_period_samples is None else delay_period_samples,
        "delay_period_samples",
        1,
        error=CostError,
    )
    mux = int(clock_hz // rates.fs_out_hz)
    k = mux if share else 1
    t_bits = (rates.coeff_period_samples - 1).bit_length()
    dn_bits = (delay_period - 1).bit_length()

    def product(stage: str, what: str, a_bits: int, b_bits: int, count: int) -> Product:
        return Product(stage, what, a_bits, b_bits, count, multiplier_blocks(a_bits, b_bits, target), k)

    y_bits, a_bits = fir.out.format.bits, c.out.format.bits
    products = [product(STAGES[0], "h x x_I, h x x_Q", fir.tap_bits, cfg.adc.bits, 2 * N_TAPS)]
    if form == "direct":
        products += [
            product("delay", "tau1 x (n - n_eff)", d.rate_bits, dn_bits + 1, 1),
            product(STAGES[1], "a1 x t, b1 x t", c.slope_bits, t_bits + 1, 2),
        ]
    if karatsuba:
        products += [
            product(STAGES[2], "a x (y_I + y_Q)", a_bits, y_bits + 1, 1),
            product(STAGES[2], "y_I x (b - a), y_Q x (a + b)", y_bits, a_bits + 1, 2),
        ]
    else:
        products.append(product(STAGES[2], "y_I x a, y_Q x b, y_I x b, y_Q x a", y_bits, a_bits, 4))

    per_stream: dict[tuple[int, int, int], int] = {}
    for a, p, t, _ in topo.paths:
        per_stream[(a, p, t)] = per_stream.get((a, p, t), 0) + 1
    most = max(per_stream.values())

    def memory(what: str, depth: int, width: int, banks: int) -> Memory:
        fit = memory_blocks(-(-depth // banks), width, target.memory)
        return Memory(what, depth, width, banks, fit, -(-most // k), sum(-(-n // k) for n in per_stream.values()))

    history = (1 << d.int_bits) + N_TAPS + 1  # inputs q(n) - 2**int_bits - 3 ... q(n) + 5 (sections 4, 5)
    memories = (
        memory("FIR table", fir.n_phases, N_TAPS * fir.tap_bits, 1),
        memory("input history", history, 2 * cfg.adc.bits, N_TAPS),
    )

    words = register_layouts(cfg)
    active = d.tau0_format.bits + d.tau1_format.bits + 2 * (c.c0_format.bits + c.c1_format.bits)
    if form == "accumulator":
        coeff_acc = max(c.reg_bits - 1 + c.slope_shift, c.slope_bits - 1 + t_bits) + 2
        state = d.int_bits + d.frac_bits + d.rate_shift + 1 + 2 * coeff_acc
    else:
        state = dn_bits
    registers = Registers(active, words["delay"]["bits"] + words["coeff"]["bits"], state)
    address = 1 + max(1, (len(topo.paths) - 1).bit_length())  # kind, path index: the RTL's register port
    link = Link(
        address + words["delay"]["bits"],
        rates.fs_out_hz / delay_period,
        address + words["coeff"]["bits"],
        rates.fs_out_hz / rates.coeff_period_samples,
    )
    adders = 0
    for t in range(topo.n_tunings):
        for b in range(topo.beams_per_tuning):
            n = len(topo.subset(t, b))
            adders += len(topo.pols) * 2 * (n - 1) * (cfg.product.format.bits + (n - 1).bit_length())
    return Cost(
        target,
        clock_hz,
        rates.fs_out_hz,
        mux,
        share,
        form,
        karatsuba,
        topo,
        most,
        tuple(products),
        memories,
        registers,
        link,
        adders,
    )
