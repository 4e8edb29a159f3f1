"""The fused kernel: stages b1 (delay, position), b2 (FIR), c (coefficient), d (multiply), e (beam sum).

One kernel thread owns a group of beams and a run of consecutive outputs.  The host's FIR plan
(layout below) puts paths that read the same stream with the same delay records in the block into
one FIR group, which computes position and FIR once for all of them (the beams of a tuning,
steered by their coefficients alone, share their delay loads); a group is the set of beams linked
by FIR groups, one beam where nothing is shared.  For each FIR group of its group (in path order,
so each stream's input is read sequentially) the thread makes three passes over the run:

1. position and FIR sums, once, one delay segment's piece of the run at a time (the closed form
   where the piece starts): the resampler position and the delay accumulator advance by additions
   (:func:`ifproc.datapath.resampler.wp_advance`), the FIR window slides through registers and
   loads only the new samples, and one multiply-accumulate per tap gives the I and Q sums in one
   packed word where ifproc.datapath.fir.swar_ok holds (two words otherwise); they go to the FIR
   rows of the thread's slot.  On the CPU where ifproc.datapath.fir.fir_lanes_ok holds and no
   taps are recorded, the positions are stepped in eight lanes
   (:func:`ifproc.datapath.resampler.wp_positions_run`, each lane from its closed form
   :func:`ifproc.datapath.resampler.wp_state_at`), and the sums and the FIR requantization are
   computed in int32 lanes (:func:`ifproc.datapath.fir.wp_fir_lanes_run`, with taps too), which
   then does pass 2's work;
2. FIR requantization, once, in SIMD lanes where every requantization point clamps (see
   :func:`ifproc.datapath.requant.clamps`), one output at a time otherwise: the sums become output
   pairs (not run where pass 1 requantized in lanes);
3. for each path of the FIR group, everything after, eight outputs per step in SIMD lanes where
   every point clamps, one at a time otherwise and around coefficient epochs: the path's own
   coefficient accumulators (the hardware form of :mod:`ifproc.datapath.coeff`), the complex
   multiply, and either the beam requantization (a beam of one path) or the exact int64 beam sum
   in the beam's rows of the slot.

Beams of several paths are requantized after the group's last FIR group.  The sums are exact
integers, so their order does not matter, and every partial sum is bounded like the whole (Config
validation, docs/fixed-point.md section 9).  The closed forms (with their divisions) run only where
a run, a delay segment or a coefficient epoch starts.  The bits are those of the per-stage
reference functions; the stage arithmetic lives in the stage modules.

Every array is one-dimensional with explicit offsets: warp then specializes the kernel for unit
strides, which removes a multiply per index.  The scratch and each output are passed as two views
of one memory, by word and by LANES words (whole-vector loads and stores): a @wp.struct of the two
views, one argument per output, compiled to the same vector code but made the SIMD form 2-3 %
slower (issue 22, measured against these separate arguments), so they stay two arguments.  A slot
is the scratch of one kernel thread at a time: on the CPU a launch runs its threads one after
another, so each launch (part) needs one slot; on a GPU every kernel thread has its own.

Names in the kernel code (``8`` at the end of a name: the same for eight outputs in SIMD lanes):

===================  ==============================================================================
p, j                 path index (paths grouped by beam), its beam's index
g, f, e, ent         group, FIR group and entry index in the FIR plan `plan`; ent: the entry's offset
i0, i1               the run: outputs [i0, i1) of the block (block-relative; element 0 is n_lo)
n, n_first           absolute output sample index, the run's first
r, n_run             output index within the run, the run's length
m, ph, rem           resampler position: input sample m (tap 3 of the window), FIR phase, remainder
tacc, t1_lo          delay accumulator's low part, tau1's low part (below 2**rate_shift)
dm*, dph*, drem*     per-sample steps of (m, ph, rem); 0 or 1: without or with the accumulator's carry
w0 .. w7             the FIR window x[m-3 .. m+4], packed I + Q * 2**32 (fir.wp_pack_iq)
s_i, s_q             the FIR's exact sums (s_i alone holds both, packed, where swar)
k, u                 index of the active delay / coefficient record in the timeline `tl`
rec_d, rec_c         offset of that record in `tl` (its fields at REC_N, REC_TAU0, ... from there)
acc_a, acc_b         coefficient accumulators A, B; ra1, rb1 their slopes a1, b1
yi, yq / a, b        FIR output (a _pair word in the slot after pass 2) / coefficient after requantization
re, im / bre, bim    product / beam after requantization
sf, sc, sp, sb       saturated components of the FIR, coefficient, product, beam requantization
n_sat, c_*           a run's saturation counts: 16-bit fields of one int64 (one output at a time),
                     sums of lane masks (eight at a time); n_fir_sat: the FIR group's FIR count
slot, r_si .. r_im   the thread's scratch slot; offsets of its rows (FIR sums I, Q; r_y: FIR output;
                     a beam's sums re, im at its sum_row)
o_beam, o_path       (I, Q) pair index of the next beam output, of the next tap output
jj, m_off            history index of x[m - 3], and m - jj
r_end, n_lane        the end of a delay segment's piece of the run; outputs per lane of its positions
lm, lph, lrem, ltacc the stepping state (m, ph, rem, tacc) of each lane's first output
===================  ==============================================================================
"""

from __future__ import annotations

import warp as wp

from .beam import wp_beam, wp_beam8
from .cmul import wp_cmul
from .coeff import wp_coeff, wp_coeff_start
from .config import Config
from .fir import (
    fir_lanes_ok,
    wp_fir,
    wp_fir8,
    wp_fir_lanes_run,
    wp_fir_packed_sum,
    wp_fir_sums,
    wp_unpack_iq,
    wp_unpack_iq8,
)
from .requant import C_REQUANTIZE8, LANES, RequantParams, clamps, requant_params, vec8l
from .resampler import wp_advance, wp_delay_register, wp_positions_run, wp_segment_steps, wp_state_at

NO_MORE = 2**62  # "no next load" sentinel, beyond every valid sample index
# Outputs per kernel thread at most: the saturation counts of a run (two per output and stage at
# most, 2**14) live in 16-bit fields of one int64.
MAX_CHUNK_SAMPLES = 8192
# A slot's scratch rows: FIR sums I, Q first, then re, im sums of each beam of several paths that
# the thread's group sums (Emulator sizes slots for the group with the most).
FIR_ROWS = 2
SUM_ROWS = 2
_L = wp.constant(wp.int32(LANES))
# Outputs per lane at least for the positions in lanes (fewer: one at a time): each further lane
# starts from a closed form (three divisions).
POSITION_LANE_MIN = wp.constant(wp.int32(16))

# What a path's run does with its products (per thread, so the branch is uniform and predictable).
TO_BEAM = 0  # the beam has this path only: requantize and store the beam
SUM_FIRST = 1  # first of several paths: store the exact product into the beam's sum
SUM_ADD = 2  # later paths: add into the sum

# The register timeline `tl`: the register loads that govern one block, in one int64 array written
# by the host (Emulator._timeline) with these constants and read here through them:
#   tl[p], p = 0 .. n_paths                 path p's delay records are k = tl[p] .. tl[p + 1] - 1
#   tl[seg_off + DELAY_RECORD * k + f]       field f of delay record k
#   tl[upd_ptr_off + p], p = 0 .. n_paths   path p's coefficient records are u = tl[upd_ptr_off + p] ..
#   tl[upd_off + COEFF_RECORD * u + f]       field f of coefficient record u
# A record holds these fields of a load (ifproc.datapath.stream.DelayLoad, CoeffLoad), in this order.
DELAY_FIELDS = ("n", "tau0", "tau1")
COEFF_FIELDS = ("n", "a0", "a1", "b0", "b1")
DELAY_RECORD = len(DELAY_FIELDS)  # 3 words
COEFF_RECORD = len(COEFF_FIELDS)  # 5 words
REC_N = 0  # both kinds: the output sample index at which the load takes effect
REC_TAU0, REC_TAU1 = 1, 2
REC_A0, REC_A1, REC_B0, REC_B1 = 1, 2, 3, 4
assert [DELAY_FIELDS[f] for f in (REC_N, REC_TAU0, REC_TAU1)] == ["n", "tau0", "tau1"]
assert [COEFF_FIELDS[f] for f in (REC_N, REC_A0, REC_A1, REC_B0, REC_B1)] == ["n", "a0", "a1", "b0", "b1"]

# The FIR plan `plan`: how one block's paths share position/FIR computations, in one int32 array
# written by the host (Emulator._fir_plan) with these constants.  A FIR group is a set of paths
# that read the same stream with the same delay records in the block (so the same FIR sums); a
# group is a set of beams linked by FIR groups; a kernel thread owns a group and a run.
#   plan[g], g = 0 .. n_groups               group g's FIR groups are f = plan[g] .. plan[g + 1] - 1
#   plan[plan_fir_off + f], f = 0 .. n_firs   FIR group f's entries are e = plan[plan_fir_off + f] .. - 1
#   plan[plan_entry_off + ENTRY * e + f]      field f of entry e: a path of the FIR group (the first
#                                            entry's path computes its sums), in processing order
ENTRY_FIELDS = ("path", "beam", "mode", "row")  # row: first slot row of the beam's sums (SUM_* modes)
ENTRY = len(ENTRY_FIELDS)  # 4 words
ENT_PATH, ENT_BEAM, ENT_MODE, ENT_ROW = 0, 1, 2, 3
assert [ENTRY_FIELDS[f] for f in (ENT_PATH, ENT_BEAM, ENT_MODE, ENT_ROW)] == ["path", "beam", "mode", "row"]


@wp.struct
class PathParams:
    n_lo: wp.int64  # output sample index of element 0
    n_out: wp.int32  # outputs in the block
    chunk: wp.int32  # outputs per kernel thread
    chunk_offset: wp.int32  # first chunk of this launch (a block is split into parts, one launch each)
    n_chunks: wp.int32  # chunks in this launch: thread t is group t / n_chunks (see the plan above)
    row_len: wp.int32  # scratch row length: the largest chunk (path_params' chunk) rounded up to LANES
    slot_rows: wp.int32  # rows per slot: FIR_ROWS + SUM_ROWS * (most beams of several paths in a group)
    slot_base: wp.int32  # thread t uses scratch slot slot_base + t * slot_step
    slot_step: wp.int32
    r_num: wp.int64  # rates.ratio: input samples per output sample = r_num / r_den
    r_den: wp.int64
    frac_bits: wp.int64  # delay.frac_bits
    n_phases: wp.int64  # fir.n_phases
    rate_shift: wp.int64  # delay.rate_shift
    x_base: wp.int64  # input sample index of column 0 of the history
    x_len: wp.int32  # samples per history row (its pitch)
    period: wp.int64  # coeff_period_samples
    slope_scale: wp.int64  # 2**slope_shift
    swar: wp.int32  # 1 where ifproc.datapath.fir.swar_ok: one multiply per tap for I and Q
    fir_lanes: wp.int32  # 1: pass 1 in SIMD lanes, the FIR requantized there (fir.fir_lanes_ok, on the CPU)
    product_lanes: wp.int32  # 1: pass 3 in SIMD lanes (every point clamps, on the CPU: wp_product_lanes_run)
    seg_off: wp.int32  # the timeline's delay records start at tl[seg_off] (layout above)
    upd_ptr_off: wp.int32  # its per-path coefficient record indices at tl[upd_ptr_off]
    upd_off: wp.int32  # its coefficient records at tl[upd_off]
    plan_fir_off: wp.int32  # the FIR plan's FIR groups start at plan[plan_fir_off] (layout above)
    plan_entry_off: wp.int32  # its entries at plan[plan_entry_off]
    n_paths: wp.int32
    rq_fir: RequantParams  # the four requantization points (Config.requant_points)
    rq_coeff: RequantParams
    rq_product: RequantParams
    rq_beam: RequantParams


def path_params(cfg: Config, chunk: int, swar: bool, cpu: bool = False) -> PathParams:
    """The fields of :class:`PathParams` that follow from the configuration, for a launch with
    `chunk` outputs per kernel thread; `swar` says whether the history's I and Q share one
    multiply per tap (where :func:`ifproc.datapath.fir.swar_ok` holds); `chunk` sizes the scratch
    rows and is the most a launch may take.  The caller sets the per-launch fields (n_lo, n_out,
    chunk (at most the given one), chunk_offset, n_chunks, slot_rows, slot_base, slot_step, x_base,
    x_len, the timeline offsets seg_off, upd_ptr_off, upd_off and the plan offsets plan_fir_off,
    plan_entry_off)."""
    if not 1 <= chunk <= MAX_CHUNK_SAMPLES:
        raise ValueError(f"CHUNK_SAMPLES = {chunk} is outside [1, {MAX_CHUNK_SAMPLES}]")
    prm = PathParams()
    prm.chunk = chunk
    prm.row_len = -(-chunk // LANES) * LANES
    prm.r_num, prm.r_den = cfg.rates.ratio
    prm.frac_bits = cfg.delay.frac_bits
    prm.n_phases = cfg.fir.n_phases
    prm.rate_shift = cfg.delay.rate_shift
    prm.period = cfg.rates.coeff_period_samples
    prm.slope_scale = 1 << cfg.coeff.slope_shift
    prm.swar = int(swar)
    prm.fir_lanes = int(cpu and fir_lanes_ok(cfg))
    prm.n_paths = len(cfg.topology.paths)
    points = cfg.requant_points
    prm.rq_fir = requant_params(points.fir.frac_in, points.fir.requant)
    prm.rq_coeff = requant_params(points.coeff.frac_in, points.coeff.requant)
    prm.rq_product = requant_params(points.product.frac_in, points.product.requant)
    prm.rq_beam = requant_params(points.beam.frac_in, points.beam.requant)
    prm.product_lanes = int(cpu and all(clamps(q) for q in (prm.rq_fir, prm.rq_coeff, prm.rq_product, prm.rq_beam)))
    return prm


# Outputs are int32 (I, Q) pairs, written as one little-endian int64 per pair: lo word I, hi word Q.
@wp.func
def _pair(re: wp.int64, im: wp.int64) -> wp.int64:
    return (re & wp.int64(0xFFFFFFFF)) + im * wp.int64(4294967296)


@wp.func
def _pair8(re: vec8l, im: vec8l) -> vec8l:
    """:func:`_pair` of eight outputs."""
    return (re & vec8l(wp.int64(0xFFFFFFFF))) + wp.cw_mul(im, vec8l(wp.int64(4294967296)))


@wp.func
def _unpack_pair(v: wp.int64):
    """(re, im) of a _pair word: the low word sign-extended without overflow, the high word."""
    re = ((v & wp.int64(0xFFFFFFFF)) ^ wp.int64(0x80000000)) - wp.int64(0x80000000)
    return re, v >> wp.int64(32)


@wp.func
def _store8(pairs: wp.array(dtype=wp.int64), pairs8: wp.array(dtype=vec8l), o: int, re: vec8l, im: vec8l):
    """Eight (re, im) pairs from pair index o: one vector store where o is a multiple of LANES."""
    v = _pair8(re, im)
    if (o & (_L - 1)) == 0:
        pairs8[o / _L] = v
    else:
        for k in range(LANES):
            pairs[o + k] = v[k]


@wp.func
def _count_set(mask_sum: vec8l) -> wp.int64:
    """How many lane masks (-1 each) were added up in mask_sum."""
    v = mask_sum
    return -(v[0] + v[1] + v[2] + v[3] + v[4] + v[5] + v[6] + v[7])


# Pass 3 of a run of outputs in SIMD lanes (CPU), n_run of them (a multiple of LANES) inside one
# coefficient epoch, where every requantization point clamps: eight int64 lanes per step (two AVX2
# registers of four), in C++ with clang's vector extensions, since warp's int64 vector operations
# leave the multiplies scalar and AVX2 has no 64-bit multiply.  Exact without a further bound: the
# accumulators are the kernel's int64 values (A + k * a1 in lane k, then + 8 * a1 per step), every
# stage output is a code of at most 32 bits (fixed.MAX_BITS), so each product is a 32 x 32 -> 64-bit
# multiply (vpmuldq: the operands are sign-extended from their low words, which the compiler sees),
# and Config validation bounds every sum below 2**62.  The requantizations are requant.C_REQUANTIZE8.
# The saturation counts come back in 16-bit fields (coefficient, product << 16, beam << 32), as the
# scalar form counts them.  On CUDA the kernel takes the scalar form (the body is empty there).
_PRODUCT_LANES_SNIPPET = f"""
#if !defined(__CUDA_ARCH__)
    typedef int64_t v8di __attribute__((vector_size(64)));
    typedef uint64_t v8du __attribute__((vector_size(64)));
    typedef int64_t v8di_u __attribute__((vector_size(64), aligned(8)));
    {C_REQUANTIZE8}
    const int64_t* y = scr.data + r_y;
    int64_t* s_re = scr.data + r_re;
    int64_t* s_im = scr.data + r_re + row;
    const v8di lane = {{0, 1, 2, 3, 4, 5, 6, 7}};
    v8di acc_a8 = acc_a + lane * ra1, acc_b8 = acc_b + lane * rb1;
    const int64_t step_a = {LANES} * ra1, step_b = {LANES} * rb1;
    v8di c_coeff = {{}}, c_prod = {{}}, c_beam = {{}};
    for (int r = 0; r < n_run; r += {LANES}) {{
        v8di yw = *(const v8di_u*)(y + r);  // FIR output pairs: I in the low word, Q in the high
        v8di yi = (v8di)((v8du)yw << 32) >> 32, yq = yw >> 32;
        v8di a = rq8(acc_a8, rq_coeff, c_coeff), b = rq8(acc_b8, rq_coeff, c_coeff);
        acc_a8 += step_a;
        acc_b8 += step_b;
        v8di a32 = (v8di)((v8du)a << 32) >> 32, b32 = (v8di)((v8du)b << 32) >> 32;  // = a, b: 32-bit codes
        v8di re = rq8(yi * a32 - yq * b32, rq_product, c_prod), im = rq8(yi * b32 + yq * a32, rq_product, c_prod);
        if (mode == {TO_BEAM}) {{
            v8di bre = rq8(re, rq_beam, c_beam), bim = rq8(im, rq_beam, c_beam);
            *(v8di_u*)(beams.data + o_beam + r) = (bre & 0xFFFFFFFF) + bim * 4294967296;
        }} else if (mode == {SUM_FIRST}) {{
            *(v8di_u*)(s_re + r) = re;
            *(v8di_u*)(s_im + r) = im;
        }} else {{
            *(v8di_u*)(s_re + r) += re;
            *(v8di_u*)(s_im + r) += im;
        }}
        if (store_taps) {{
            *(v8di_u*)(fir_out.data + o_path + r) = yw;
            *(v8di_u*)(coeff.data + o_path + r) = (a & 0xFFFFFFFF) + b * 4294967296;
            *(v8di_u*)(product.data + o_path + r) = (re & 0xFFFFFFFF) + im * 4294967296;
        }}
    }}
    int64_t n_coeff = 0, n_prod = 0, n_beam = 0;
    for (int k = 0; k < {LANES}; k++) {{
        n_coeff -= c_coeff[k];
        n_prod -= c_prod[k];
        n_beam -= c_beam[k];
    }}
    return n_coeff + (n_prod << 16) + (n_beam << 32);
#else
    return 0;
#endif
"""


@wp.func_native(_PRODUCT_LANES_SNIPPET)
def wp_product_lanes_run(
    scr: wp.array(dtype=wp.int64),  # the FIR output pairs at [r_y + r], the beam's sums at [r_re + r], [r_re + row + r]
    beams: wp.array(dtype=wp.int64),  # TO_BEAM: beam pairs from [o_beam]
    fir_out: wp.array(dtype=wp.int64),  # store_taps: FIR, coefficient, product pairs from [o_path]
    coeff: wp.array(dtype=wp.int64),
    product: wp.array(dtype=wp.int64),
    rq_coeff: RequantParams,
    rq_product: RequantParams,
    rq_beam: RequantParams,
    r_y: int,
    r_re: int,
    row: int,
    o_beam: int,
    o_path: int,
    mode: int,  # TO_BEAM, SUM_FIRST or SUM_ADD
    store_taps: int,
    n_run: int,  # a multiple of LANES, inside one coefficient epoch
    acc_a: wp.int64,  # the accumulators at the run's first output, and their slopes
    acc_b: wp.int64,
    ra1: wp.int64,
    rb1: wp.int64,
) -> wp.int64: ...


@wp.func
def _state_at(n: wp.int64, tl: wp.array(dtype=wp.int64), rec_d: int, prm: PathParams):
    """The stepping state at output n of the delay record at tl[rec_d] (resampler.wp_state_at)."""
    return wp_state_at(
        n,
        tl[rec_d + REC_N],
        tl[rec_d + REC_TAU0],
        tl[rec_d + REC_TAU1],
        prm.r_num,
        prm.r_den,
        prm.frac_bits,
        prm.n_phases,
        prm.rate_shift,
    )


def _make_path_kernel(lanes: bool, store_taps: bool):
    """The kernel for one combination of compile-time choices: `lanes` (stage 2 in SIMD lanes, every
    requantization point clamps) and `store_taps` (also write the FIR, coefficient and product)."""

    @wp.func
    def _fir_run(
        p: int,  # the path (index into path_stream and the timeline's delay records)
        i0: int,  # the run: outputs [i0, i1) of the block, block-relative (prm.n_lo is element 0)
        i1: int,
        slot: int,  # this thread's scratch slot in scr
        x: wp.array(dtype=wp.int64),  # packed input history [stream * x_len + m - x_base] (fir.wp_pack_iq)
        path_stream: wp.array(dtype=wp.int32),  # [path]: the stream (history row) the path reads
        tl: wp.array(dtype=wp.int64),  # the register timeline (layout: DELAY_RECORD, COEFF_RECORD above)
        taps: wp.array(dtype=vec8l),  # [phase]: the FIR tap row
        taps2: wp.array(dtype=wp.int32),  # the same, each tap twice (fir.dup_taps), where fir_lanes
        prm: PathParams,  # the launch's parameters
        scr: wp.array(dtype=wp.int64),  # [(slot * slot_rows + row) * row_len + r]: FIR sums, beam sums
        index_error: wp.array(dtype=wp.int32),  # [0]: set if a window fell outside x (a bug, never data)
        resampler: wp.array(dtype=wp.int64),  # store_taps: (u, tau) pairs of path p from [p * n_out + i0]
    ):
        """Pass 1 over outputs [i0, i1) of path p, for every path of its FIR group: b1 delay register
        and resampler position (advanced by additions, closed form where a delay segment starts),
        b2 FIR window and exact sums, stored in the slot's FIR rows; where fir_lanes, the FIR
        output pairs instead (pass 2 in the same lanes), and its saturated components are returned
        (0 otherwise).  With store_taps, also the resampler tap of path p: u = (m - q(n)) *
        n_phases + phase and the delay tau(n), the state this pass steps (tau by its whole part and
        the accumulator's carry)."""
        n_first = prm.n_lo + wp.int64(i0)
        n_run = i1 - i0
        row = prm.row_len
        r_si = slot * prm.slot_rows * row  # the slot's FIR rows
        r_sq = r_si + row
        m_lo = prm.x_base + wp.int64(3)  # window x[m-3 .. m+4] inside the history row
        m_hi = prm.x_base + wp.int64(prm.x_len - 5)
        m_off = m_lo - wp.int64(path_stream[p] * prm.x_len)  # history index of x[m - 3] is m - m_off
        swar = prm.swar
        fir_lanes = prm.fir_lanes
        n_ph = prm.n_phases
        two_s = prm.r_den * (wp.int64(2) << prm.frac_bits)
        one_rs = wp.int64(1) << prm.rate_shift
        seg = prm.seg_off  # delay records
        k = int(tl[p])
        k_end = int(tl[p + 1])
        while k + 1 < k_end and tl[seg + DELAY_RECORD * (k + 1) + REC_N] <= n_first:
            k = k + 1
        m_prev = wp.int64(0)
        tau = wp.int64(0)  # store_taps: the delay tau(n) in force, and tau1's whole part
        t1_hi = wp.int64(0)
        o_res = int(0)
        if wp.static(store_taps):
            o_res = p * prm.n_out + i0
        # the window as eight scalars: a vector local would live on the stack
        w0 = wp.int64(0)
        w1 = wp.int64(0)
        w2 = wp.int64(0)
        w3 = wp.int64(0)
        w4 = wp.int64(0)
        w5 = wp.int64(0)
        w6 = wp.int64(0)
        w7 = wp.int64(0)
        r = int(0)
        # one delay segment's piece of the run at a time (while loops: warp's range() loops carry a
        # step-sign test and compile to more code)
        while r < n_run:
            n = n_first + wp.int64(r)
            if r > 0:
                k = k + 1
            next_seg = wp.int64(NO_MORE)
            if k + 1 < k_end:
                next_seg = tl[seg + DELAY_RECORD * (k + 1) + REC_N]
            r_end = int(wp.max(wp.int64(r + 1), wp.min(wp.int64(n_run), next_seg - n_first)))
            rec_d = seg + DELAY_RECORD * k
            m, ph, rem, tacc = _state_at(n, tl, rec_d, prm)
            t1_lo, dm0, dph0, drem0, dm1, dph1, drem1 = wp_segment_steps(
                tl[rec_d + REC_TAU1], prm.r_num, prm.r_den, prm.frac_bits, n_ph, prm.rate_shift
            )
            n_lane = int(0)  # outputs per lane of the positions in lanes (none: one at a time below)
            if fir_lanes != 0 and not wp.static(store_taps):
                n_lane = (r_end - r) / _L
            if n_lane >= POSITION_LANE_MIN:
                # the positions only, in eight lanes of n_lane outputs each from their closed forms;
                # the rest of the piece one at a time below, the sums in lanes after the pass
                lm = vec8l()
                lph = vec8l()
                lrem = vec8l()
                ltacc = vec8l()
                lane = int(0)
                while lane < _L:
                    m_k, ph_k, rem_k, tacc_k = _state_at(n + wp.int64(lane * n_lane), tl, rec_d, prm)
                    lm[lane] = m_k
                    lph[lane] = ph_k
                    lrem[lane] = rem_k
                    ltacc[lane] = tacc_k
                    lane = lane + 1
                bad = wp_positions_run(
                    scr,
                    r_sq,
                    r,
                    n_lane,
                    lm,
                    lph,
                    lrem,
                    ltacc,
                    t1_lo,
                    one_rs,
                    two_s,
                    n_ph,
                    dm0,
                    dph0,
                    drem0,
                    dm1,
                    dph1,
                    drem1,
                    m_off,
                    m_lo,
                    m_hi,
                )
                if bad != 0:
                    index_error[0] = 1
                r = r + _L * n_lane
                n = n_first + wp.int64(r)
                m, ph, rem, tacc = _state_at(n, tl, rec_d, prm)
            if wp.static(store_taps):
                t1_hi = tl[rec_d + REC_TAU1] >> prm.rate_shift
                tau = wp_delay_register(
                    n, tl[rec_d + REC_N], tl[rec_d + REC_TAU0], tl[rec_d + REC_TAU1], prm.rate_shift
                )
            reload = int(1)  # the window must be loaded whole (segment start, or m moved by 0 or > 2)
            while r < r_end:
                # every window index is checked, though validation makes a miss impossible
                s_i = wp.int64(0)  # the packed sum where swar
                s_q = wp.int64(0)
                if m < m_lo or m > m_hi:
                    index_error[0] = 1
                    reload = 1
                elif fir_lanes != 0:
                    # the position only (s_i: jj + ph * 2**32); the sums follow in lanes, below
                    s_i = wp.int64(m - m_off) + ph * wp.int64(4294967296)
                else:
                    jj = int(m - m_off)
                    dm = m - m_prev
                    if reload == 1 or dm < wp.int64(1) or dm > wp.int64(2):
                        w0 = x[jj]
                        w1 = x[jj + 1]
                        w2 = x[jj + 2]
                        w3 = x[jj + 3]
                        w4 = x[jj + 4]
                        w5 = x[jj + 5]
                        reload = 0
                    else:
                        # slide by one or two samples without a branch on which
                        two = dm == wp.int64(2)
                        w0 = wp.where(two, w2, w1)
                        w1 = wp.where(two, w3, w2)
                        w2 = wp.where(two, w4, w3)
                        w3 = wp.where(two, w5, w4)
                        w4 = wp.where(two, w6, w5)
                        w5 = wp.where(two, w7, w6)
                    w6 = x[jj + 6]
                    w7 = x[jj + 7]
                    if swar != 0:
                        s_i = wp_fir_packed_sum(taps[int(ph)], w0, w1, w2, w3, w4, w5, w6, w7)
                    else:
                        s_i, s_q = wp_fir_sums(taps[int(ph)], w0, w1, w2, w3, w4, w5, w6, w7)
                m_prev = m
                if fir_lanes != 0:
                    scr[r_sq + r] = s_i  # out of range: position 0, read in range (the block is refused)
                else:
                    scr[r_si + r] = s_i
                    if swar == 0:
                        scr[r_sq + r] = s_q
                tacc_next = tacc + t1_lo
                if wp.static(store_taps):
                    resampler[o_res + r] = _pair((m - (n * prm.r_num) / prm.r_den) * n_ph + ph, tau)
                m, ph, rem, tacc = wp_advance(
                    m, ph, rem, tacc, t1_lo, one_rs, two_s, n_ph, dm0, dph0, drem0, dm1, dph1, drem1
                )
                if wp.static(store_taps):
                    tau = tau + t1_hi + wp.where(tacc == tacc_next, wp.int64(0), wp.int64(1))  # the carry
                n = n + wp.int64(1)
                r = r + 1
        n_fir_sat = wp.int64(0)
        if fir_lanes != 0:
            n_fir_sat = wp.int64(wp_fir_lanes_run(x, taps2, scr, r_sq, r_si, n_run, prm.rq_fir))
        return n_fir_sat

    @wp.func
    def _fir_out(
        i0: int,  # the run: outputs [i0, i1) of the block
        i1: int,
        slot: int,  # this thread's scratch slot in scr, its FIR rows filled by _fir_run
        prm: PathParams,  # the launch's parameters
        scr: wp.array(dtype=wp.int64),  # [(slot * slot_rows + row) * row_len + r]: FIR sums, beam sums
        scr8: wp.array(dtype=vec8l),  # the same memory, LANES words per element
    ) -> wp.int64:
        """Pass 2, b2 FIR requantization of the run, once for every path of the FIR group: the sums in the
        slot's FIR rows become output (I, Q) pairs (see _pair) in its first row, eight at a time
        where `lanes`.  Returns the saturated components (each path of the group counts them)."""
        n_run = i1 - i0
        row = prm.row_len
        r_si = slot * prm.slot_rows * row
        swar = prm.swar
        rq_fir = prm.rq_fir
        n_sat = wp.int64(0)
        c_fir = vec8l()
        r = int(0)
        while r < n_run:
            group = False
            if wp.static(lanes):
                group = (r & (_L - 1)) == 0 and r + _L <= n_run
            if group:
                g = (r_si + r) / _L
                si8 = scr8[g]
                sq8 = vec8l()
                if swar != 0:
                    si8, sq8 = wp_unpack_iq8(si8)
                else:
                    sq8 = scr8[g + row / _L]
                yi8, yq8, sf8 = wp_fir8(si8, sq8, rq_fir)
                scr8[g] = _pair8(yi8, yq8)
                c_fir = c_fir + sf8
                r = r + _L
            else:
                s_i = scr[r_si + r]
                s_q = wp.int64(0)
                if swar != 0:
                    s_i, s_q = wp_unpack_iq(s_i)
                else:
                    s_q = scr[r_si + row + r]
                yi, yq, sf = wp_fir(s_i, s_q, rq_fir)
                scr[r_si + r] = _pair(yi, yq)
                n_sat = n_sat + wp.int64(sf)
                r = r + 1
        return n_sat + _count_set(c_fir)

    @wp.func
    def _product_run(
        p: int,  # the path (index into the timeline's coefficient records, the tap outputs, sat)
        j: int,  # its beam
        mode: int,  # what to do with the products: TO_BEAM, SUM_FIRST or SUM_ADD
        sum_row: int,  # SUM_*: the slot row of the beam's re sums (im in the next)
        n_fir_sat: wp.int64,  # the run's FIR saturations (_fir_out, or _fir_run where fir_lanes)
        i0: int,  # the run: outputs [i0, i1) of the block, block-relative (prm.n_lo is element 0)
        i1: int,
        slot: int,  # this thread's scratch slot in scr, its first row holding the FIR output (pass 2)
        tl: wp.array(dtype=wp.int64),  # the register timeline (layout: DELAY_RECORD, COEFF_RECORD above)
        prm: PathParams,  # the launch's parameters
        scr: wp.array(dtype=wp.int64),  # [(slot * slot_rows + row) * row_len + r]: FIR sums, beam sums
        scr8: wp.array(dtype=vec8l),  # the same memory, LANES words per element
        beams: wp.array(dtype=wp.int64),  # [beam * n_out + i]: (I, Q) int32 pairs (see _pair), TO_BEAM only
        beams8: wp.array(dtype=vec8l),  # the same memory, LANES pairs per element
        fir_out: wp.array(dtype=wp.int64),  # [path * n_out + i]: FIR output pairs, written only if store_taps
        fir_out8: wp.array(dtype=vec8l),  # the same memory, LANES pairs per element
        coeff: wp.array(dtype=wp.int64),  # [path * n_out + i]: coefficient (a, b) pairs, if store_taps
        coeff8: wp.array(dtype=vec8l),  # the same memory, LANES pairs per element
        product: wp.array(dtype=wp.int64),  # [path * n_out + i]: product pairs, if store_taps
        product8: wp.array(dtype=vec8l),  # the same memory, LANES pairs per element
        sat: wp.array(dtype=wp.int32),  # saturations [(fir, coeff, product) * n_paths + path], [3 * n_paths + beam]
    ):
        """Pass 3 over outputs [i0, i1) of path p (of beam j), from the FIR output in the slot: c
        coefficient accumulators and requantization (reloaded where an epoch starts), d complex
        multiply, then by `mode` e beam requantization and store (TO_BEAM) or the exact beam sum in
        the slot (SUM_FIRST, SUM_ADD), eight outputs at a time where `lanes`; the run's saturation
        counts go to `sat`."""
        n_first = prm.n_lo + wp.int64(i0)
        n_run = i1 - i0
        row = prm.row_len
        r_y = slot * prm.slot_rows * row  # the FIR output row
        r_re = (slot * prm.slot_rows + sum_row) * row  # the beam's sum rows (SUM_* modes)
        r_im = r_re + row
        rq_coeff = prm.rq_coeff  # local copies: struct fields would be reloaded after every store
        rq_product = prm.rq_product
        rq_beam = prm.rq_beam
        period = prm.period
        upd = prm.upd_off  # coefficient records
        u = int(tl[prm.upd_ptr_off + p])
        u_end = int(tl[prm.upd_ptr_off + p + 1])
        next_epoch = n_first  # coefficient loads happen at epoch boundaries only
        acc_a = wp.int64(0)
        acc_b = wp.int64(0)
        ra1 = wp.int64(0)
        rb1 = wp.int64(0)
        # saturation counts of (coeff, product, beam): 16-bit fields of n_sat (a run has at most
        # MAX_CHUNK_SAMPLES outputs, two components each), the lanes' counts added in the same fields
        n_sat = wp.int64(0)
        product_lanes = prm.product_lanes
        o_beam = j * prm.n_out + i0  # pair indices
        o_path = int(0)
        if wp.static(store_taps):
            o_path = p * prm.n_out + i0  # (would overflow int32 without taps: INDEX_LIMIT covers taps only)
        n = n_first
        r = int(0)
        while r < n_run:
            if n >= next_epoch:
                while u + 1 < u_end and tl[upd + COEFF_RECORD * (u + 1) + REC_N] <= n:
                    u = u + 1
                t = n - (n / period) * period  # n >= 0: truncation is floor
                next_epoch = n - t + period
                rec_c = upd + COEFF_RECORD * u
                ra1 = tl[rec_c + REC_A1]
                rb1 = tl[rec_c + REC_B1]
                acc_a = wp_coeff_start(tl[rec_c + REC_A0], ra1, t, prm.slope_scale)
                acc_b = wp_coeff_start(tl[rec_c + REC_B0], rb1, t, prm.slope_scale)
            n_lanes = int(0)  # outputs taken in lanes: whole steps of LANES up to the run's or the epoch's end
            if wp.static(lanes):  # noqa: SIM102  (wp.static folds a condition of its own only)
                if product_lanes != 0:
                    n_lanes = int(wp.min(wp.int64(n_run - r), next_epoch - n))
                    n_lanes = n_lanes - n_lanes % _L
                    if n_lanes > 0:
                        n_sat = n_sat + wp_product_lanes_run(
                            scr,
                            beams,
                            fir_out,
                            coeff,
                            product,
                            rq_coeff,
                            rq_product,
                            rq_beam,
                            r_y + r,
                            r_re + r,
                            row,
                            o_beam,
                            o_path,
                            mode,
                            wp.static(int(store_taps)),
                            n_lanes,
                            acc_a,
                            acc_b,
                            ra1,
                            rb1,
                        )
                        acc_a = acc_a + wp.int64(n_lanes) * ra1
                        acc_b = acc_b + wp.int64(n_lanes) * rb1
                        o_beam = o_beam + n_lanes
                        o_path = o_path + n_lanes
                        n = n + wp.int64(n_lanes)
                        r = r + n_lanes
            if n_lanes == 0:
                yi, yq = _unpack_pair(scr[r_y + r])
                a, b, sc = wp_coeff(acc_a, acc_b, rq_coeff)
                re, im, sp = wp_cmul(yi, yq, a, b, rq_product)
                n_sat = n_sat + wp.int64(sc) + (wp.int64(sp) << wp.int64(16))
                if mode == TO_BEAM:
                    bre, bim, sb = wp_beam(re, im, rq_beam)
                    beams[o_beam] = _pair(bre, bim)
                    n_sat = n_sat + (wp.int64(sb) << wp.int64(32))
                elif mode == SUM_FIRST:
                    scr[r_re + r] = re
                    scr[r_im + r] = im
                else:
                    scr[r_re + r] = scr[r_re + r] + re
                    scr[r_im + r] = scr[r_im + r] + im
                if wp.static(store_taps):
                    fir_out[o_path] = _pair(yi, yq)
                    coeff[o_path] = _pair(a, b)
                    product[o_path] = _pair(re, im)
                acc_a = acc_a + ra1
                acc_b = acc_b + rb1
                o_beam = o_beam + 1
                o_path = o_path + 1
                n = n + wp.int64(1)
                r = r + 1
        # Each launch part has its own status words: CPU launches are serial inside, so the atomics
        # only matter on CUDA, and no two host threads ever add to the same counter.
        field = wp.int64(0xFFFF)
        wp.atomic_add(sat, p, wp.int32(n_fir_sat))
        wp.atomic_add(sat, prm.n_paths + p, wp.int32(n_sat & field))
        wp.atomic_add(sat, 2 * prm.n_paths + p, wp.int32((n_sat >> wp.int64(16)) & field))
        n_beam = wp.int32((n_sat >> wp.int64(32)) & field)
        if n_beam > 0:
            wp.atomic_add(sat, 3 * prm.n_paths + j, n_beam)

    @wp.func
    def _beam_out(
        j: int,  # the beam
        sum_row: int,  # the slot row of its re sums (im in the next)
        i0: int,  # the run: outputs [i0, i1) of the block
        i1: int,
        slot: int,
        prm: PathParams,
        scr: wp.array(dtype=wp.int64),
        scr8: wp.array(dtype=vec8l),
        beams: wp.array(dtype=wp.int64),
        beams8: wp.array(dtype=vec8l),
        sat: wp.array(dtype=wp.int32),
    ):
        """Requantize the exact sums of a beam of several paths (Topology refuses empty beams)."""
        n_run = i1 - i0
        row = prm.row_len
        r_re = (slot * prm.slot_rows + sum_row) * row
        rq_beam = prm.rq_beam
        n_beam = wp.int64(0)
        c_beam = vec8l()
        o = j * prm.n_out + i0
        r = int(0)
        while r < n_run:
            group = False
            if wp.static(lanes):
                group = (r & (_L - 1)) == 0 and r + _L <= n_run
            if group:
                g = (r_re + r) / _L
                bre8, bim8, sb8 = wp_beam8(scr8[g], scr8[g + row / _L], rq_beam)
                _store8(beams, beams8, o, bre8, bim8)
                c_beam = c_beam + sb8
                o = o + _L
                r = r + _L
            else:
                bre, bim, sb = wp_beam(scr[r_re + r], scr[r_re + row + r], rq_beam)
                beams[o] = _pair(bre, bim)
                n_beam = n_beam + wp.int64(sb)
                o = o + 1
                r = r + 1
        total = wp.int32(n_beam + _count_set(c_beam))
        if total > 0:
            wp.atomic_add(sat, 3 * prm.n_paths + j, total)

    @wp.kernel(enable_backward=False)
    def path_kernel(
        x: wp.array(dtype=wp.int64),  # packed input history [stream * x_len + m - x_base] (fir.wp_pack_iq)
        path_stream: wp.array(dtype=wp.int32),  # [path]: the stream (history row) the path reads
        plan: wp.array(dtype=wp.int32),  # the FIR plan of the block (layout above; Emulator._fir_plan)
        tl: wp.array(dtype=wp.int64),  # the register timeline of the block (layout above; Emulator._timeline)
        taps: wp.array(dtype=vec8l),  # [phase]
        taps2: wp.array(dtype=wp.int32),  # [phase * 16 + 2 * k + iq] (fir.dup_taps), read where fir_lanes
        prm: PathParams,
        scr: wp.array(dtype=wp.int64),  # [(slot * slot_rows + row) * row_len + r] scratch
        scr8: wp.array(dtype=vec8l),  # the same memory, LANES words per element
        beams: wp.array(dtype=wp.int64),  # [beam * n_out + i]: (I, Q) int32 pairs (see _pair)
        beams8: wp.array(dtype=vec8l),  # the same memory, LANES pairs per element
        fir_out: wp.array(dtype=wp.int64),  # [path * n_out + i], written only if store_taps
        fir_out8: wp.array(dtype=vec8l),
        coeff: wp.array(dtype=wp.int64),
        coeff8: wp.array(dtype=vec8l),
        product: wp.array(dtype=wp.int64),
        product8: wp.array(dtype=vec8l),
        resampler: wp.array(dtype=wp.int64),  # [path * n_out + i]: (u, tau) pairs, written only if store_taps
        sat: wp.array(dtype=wp.int32),  # [(fir, coeff, product) * n_paths + path], then [3 * n_paths + beam]
        index_error: wp.array(dtype=wp.int32),  # [1]: set if a window fell outside x (a bug, never data)
    ):
        tid = wp.tid()
        g = tid / prm.n_chunks
        i0 = (tid - g * prm.n_chunks + prm.chunk_offset) * prm.chunk
        i1 = wp.min(i0 + prm.chunk, prm.n_out)
        slot = prm.slot_base + tid * prm.slot_step
        fir_off = prm.plan_fir_off
        ent_off = prm.plan_entry_off
        f = plan[g]
        f_end = plan[g + 1]
        while f < f_end:
            e = plan[fir_off + f]
            e_end = plan[fir_off + f + 1]
            p0 = plan[ent_off + ENTRY * e + ENT_PATH]
            n_fir_sat = _fir_run(
                p0,
                i0,
                i1,
                slot,
                x,
                path_stream,
                tl,
                taps,
                taps2,
                prm,
                scr,
                index_error,
                resampler,
            )
            if wp.static(store_taps):
                # the FIR group's other paths share the delay records, so the position: copy it
                e2 = e + 1
                while e2 < e_end:
                    o_to = plan[ent_off + ENTRY * e2 + ENT_PATH] * prm.n_out + i0
                    o_from = p0 * prm.n_out + i0
                    r = int(0)
                    while r < i1 - i0:
                        resampler[o_to + r] = resampler[o_from + r]
                        r = r + 1
                    e2 = e2 + 1
            if prm.fir_lanes == 0:
                n_fir_sat = _fir_out(i0, i1, slot, prm, scr, scr8)
            while e < e_end:
                ent = ent_off + ENTRY * e
                _product_run(
                    plan[ent + ENT_PATH],
                    plan[ent + ENT_BEAM],
                    plan[ent + ENT_MODE],
                    plan[ent + ENT_ROW],
                    n_fir_sat,
                    i0,
                    i1,
                    slot,
                    tl,
                    prm,
                    scr,
                    scr8,
                    beams,
                    beams8,
                    fir_out,
                    fir_out8,
                    coeff,
                    coeff8,
                    product,
                    product8,
                    sat,
                )
                e = e + 1
            f = f + 1
        # the beams summed in the slot: each has one SUM_FIRST entry in the group
        e = plan[fir_off + plan[g]]
        e_end = plan[fir_off + f_end]
        while e < e_end:
            ent = ent_off + ENTRY * e
            if plan[ent + ENT_MODE] == SUM_FIRST:
                _beam_out(plan[ent + ENT_BEAM], plan[ent + ENT_ROW], i0, i1, slot, prm, scr, scr8, beams, beams8, sat)
            e = e + 1

    return path_kernel


# Every variant is defined at import, before any module loads (a later definition would recompile).
PATH_KERNELS = {(lanes, taps): _make_path_kernel(lanes, taps) for lanes in (False, True) for taps in (False, True)}
