"""The fused kernel: stages b1 (delay, position), b2 (FIR), c (coefficient), d (multiply), e (beam sum).

One kernel thread owns one beam and a run of consecutive outputs.  It runs the chain of each of the
beam's paths over the run (path-major, so each path's input is read sequentially) and adds the
products into an exact int64 sum per output; a beam of one path writes its requantized products
directly.  Inside a run everything advances by additions: the resampler position and the delay
accumulator (:func:`ifproc.resampler.wp_step`), the coefficient accumulators (the hardware form of
:mod:`ifproc.coeff`), and the FIR window, which slides through registers and loads only the new
samples.  The closed forms (with their divisions) run only where a run, a delay segment or a
coefficient epoch starts.  The bits are those of the per-stage reference functions; the stage
arithmetic lives in the stage modules.

Every array is one-dimensional with explicit row pitches: warp then specializes the kernel for
unit strides, which removes a multiply per index.
"""
from __future__ import annotations

import warp as wp

from .beam import wp_beam
from .cmul import wp_cmul
from .coeff import wp_coeff, wp_coeff_start
from .fir import vec8l, wp_fir, wp_fir_sums, wp_fir_sums_swar
from .fixed import RequantParams
from .resampler import wp_delay_register, wp_position, wp_step, wp_step_constants

NO_MORE = 2**62  # "no next load" sentinel, beyond every valid sample index
MAX_CHUNK_SAMPLES = 16384  # outputs per kernel thread at most: saturation counts use 16-bit fields

# What a path's run does with its products (per thread, so the branch is uniform and predictable).
TO_BEAM = 0  # the beam has this path only: requantize and store the beam
SUM_FIRST = 1  # first of several paths: store the exact product into the beam's sum
SUM_ADD = 2  # later paths: add into the sum


@wp.struct
class PathParams:
    n_lo: wp.int64  # output sample index of element 0
    n_out: wp.int32
    chunk: wp.int32  # outputs per kernel thread
    chunk_offset: wp.int32  # first chunk of this launch (launches from several host threads)
    n_chunks: wp.int32  # chunks in this launch: thread t is beam t / n_chunks
    r_num: wp.int64
    r_den: wp.int64
    frac_bits: wp.int64
    n_phases: wp.int64
    rate_shift: wp.int64
    x_base: wp.int64  # input sample index of column 0 of the history
    x_pitch: wp.int32  # history row pitch (samples)
    x_len: wp.int32  # valid samples per history row
    period: wp.int64  # coeff_period_samples
    slope_scale: wp.int64  # 2**slope_shift
    n_paths: wp.int32
    rq_fir: RequantParams
    rq_coeff: RequantParams
    rq_product: RequantParams
    rq_beam: RequantParams


def _make_path_kernel(swar: bool, store_taps: bool):
    """The kernel for one combination of the compile-time choices: `swar` (ifproc.fir.swar_ok) and
    `store_taps` (also write the FIR, coefficient and product of every path)."""

    @wp.func
    def _path_run(
        p: int, j: int, i0: int, i1: int, mode: int,
        x: wp.array(dtype=wp.int64), path_stream: wp.array(dtype=wp.int32),
        seg_ptr: wp.array(dtype=wp.int32), seg_n: wp.array(dtype=wp.int64), seg_regs: wp.array(dtype=wp.int64),
        upd_ptr: wp.array(dtype=wp.int32), upd_n: wp.array(dtype=wp.int64), upd_regs: wp.array(dtype=wp.int64),
        taps: wp.array(dtype=vec8l), prm: PathParams,
        acc: wp.array(dtype=wp.int64), beams: wp.array(dtype=wp.int32),
        fir_out: wp.array(dtype=wp.int32), coeff: wp.array(dtype=wp.int32), product: wp.array(dtype=wp.int32),
        sat: wp.array(dtype=wp.int32), index_error: wp.array(dtype=wp.int32),
    ):
        """Outputs [i0, i1) of path p (of beam j): stages b1-d, then `mode` (TO_BEAM, SUM_FIRST, SUM_ADD)."""
        # Local copies: the compiler must otherwise reload struct fields after every int64 store.
        rq_fir = prm.rq_fir
        rq_coeff = prm.rq_coeff
        rq_product = prm.rq_product
        rq_beam = prm.rq_beam
        m_lo = prm.x_base + wp.int64(3)  # window x[m-3 .. m+4] inside the history row
        m_hi = prm.x_base + wp.int64(prm.x_len - 5)
        m_off = m_lo - wp.int64(path_stream[p] * prm.x_pitch)  # history index of x[m - 3] is m - m_off
        n_ph = prm.n_phases
        two_s = prm.r_den * (wp.int64(2) << prm.frac_bits)
        one_rs = wp.int64(1) << prm.rate_shift
        n_first = prm.n_lo + wp.int64(i0)

        k = seg_ptr[p]
        k_end = seg_ptr[p + 1]
        u = upd_ptr[p]
        u_end = upd_ptr[p + 1]
        while k + 1 < k_end and seg_n[k + 1] <= n_first:
            k = k + 1
        while u + 1 < u_end and upd_n[u + 1] <= n_first:
            u = u + 1
        next_seg = wp.int64(NO_MORE)
        if k + 1 < k_end:
            next_seg = seg_n[k + 1]
        # coefficient loads only happen at epoch boundaries, so epochs are the coefficient events
        next_epoch = (n_first / prm.period + wp.int64(1)) * prm.period  # n >= 0: truncation is floor
        next_event = n_first  # the first sample sets up everything
        acc_a = wp.int64(0)
        acc_b = wp.int64(0)
        ra1 = wp.int64(0)
        rb1 = wp.int64(0)

        m = wp.int64(0)
        ph = wp.int64(0)
        rem = wp.int64(0)
        tacc = wp.int64(0)
        t1_lo = wp.int64(0)
        dm0 = wp.int64(0)
        dph0 = wp.int64(0)
        drem0 = wp.int64(0)
        dm1 = wp.int64(0)
        dph1 = wp.int64(0)
        drem1 = wp.int64(0)
        reload = int(1)  # the window must be loaded whole (start, new segment, or m moved by 0 or > 2)
        m_prev = wp.int64(0)
        # the window as eight scalars: a vector local would live on the stack
        w0 = wp.int64(0)
        w1 = wp.int64(0)
        w2 = wp.int64(0)
        w3 = wp.int64(0)
        w4 = wp.int64(0)
        w5 = wp.int64(0)
        w6 = wp.int64(0)
        w7 = wp.int64(0)
        # saturation counts of (fir, coeff, product, beam) in 16-bit fields: fewer live registers
        # (a run has at most MAX_CHUNK_SAMPLES outputs, two components each)
        n_sat = wp.int64(0)
        o_beam = (j * prm.n_out + i0) * 2
        o_path = (p * prm.n_out + i0) * 2
        n = n_first
        i = i0
        while i < i1:
            if n >= next_event:
                # a new delay segment, a new coefficient epoch, or the first sample of the run
                seg_event = n == n_first
                if n >= next_seg:
                    k = k + 1
                    next_seg = wp.int64(NO_MORE)
                    if k + 1 < k_end:
                        next_seg = seg_n[k + 1]
                    seg_event = True
                if n >= next_epoch or n == n_first:
                    if n >= next_epoch:
                        next_epoch = next_epoch + prm.period
                    while u + 1 < u_end and upd_n[u + 1] <= n:
                        u = u + 1
                    t = n - (n / prm.period) * prm.period
                    ra1 = upd_regs[4 * u + 1]
                    rb1 = upd_regs[4 * u + 3]
                    acc_a = wp_coeff_start(upd_regs[4 * u], ra1, t, prm.slope_scale)
                    acc_b = wp_coeff_start(upd_regs[4 * u + 2], rb1, t, prm.slope_scale)
                if seg_event:
                    tau1 = seg_regs[2 * k + 1]
                    prod = tau1 * (n - seg_n[k])
                    tau = wp_delay_register(n, seg_n[k], seg_regs[2 * k], tau1, prm.rate_shift)
                    tacc = prod - (prod >> prm.rate_shift) * one_rs
                    t1_lo = tau1 - (tau1 >> prm.rate_shift) * one_rs
                    m, ph, rem = wp_position(n, tau, prm.r_num, prm.r_den, prm.frac_bits, n_ph)
                    dm0, dph0, drem0 = wp_step_constants(tau1, prm.r_num, prm.r_den, prm.frac_bits, n_ph,
                                                         prm.rate_shift, wp.int64(0))
                    dm1, dph1, drem1 = wp_step_constants(tau1, prm.r_num, prm.r_den, prm.frac_bits, n_ph,
                                                         prm.rate_shift, wp.int64(1))
                    reload = 1
                next_event = wp.min(next_seg, next_epoch)

            # FIR window x[m-3 .. m+4]; every index is checked, though validation makes a miss impossible
            yi = wp.int64(0)
            yq = wp.int64(0)
            if m < m_lo or m > m_hi:
                index_error[0] = 1
                reload = 1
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
                if wp.static(swar):
                    s_i, s_q = wp_fir_sums_swar(taps[int(ph)], w0, w1, w2, w3, w4, w5, w6, w7)
                else:
                    s_i, s_q = wp_fir_sums(taps[int(ph)], w0, w1, w2, w3, w4, w5, w6, w7)
                yi, yq, sf = wp_fir(s_i, s_q, rq_fir)
                n_sat = n_sat + wp.int64(sf)
            m_prev = m
            a, b, sc = wp_coeff(acc_a, acc_b, rq_coeff)
            n_sat = n_sat + (wp.int64(sc) << wp.int64(16))
            re, im, sp = wp_cmul(yi, yq, a, b, rq_product)
            n_sat = n_sat + (wp.int64(sp) << wp.int64(32))

            if mode == TO_BEAM:
                bre, bim, sbm = wp_beam(re, im, rq_beam)
                beams[o_beam] = wp.int32(bre)
                beams[o_beam + 1] = wp.int32(bim)
                n_sat = n_sat + (wp.int64(sbm) << wp.int64(48))
            elif mode == SUM_FIRST:
                acc[o_beam] = re
                acc[o_beam + 1] = im
            else:
                acc[o_beam] = acc[o_beam] + re
                acc[o_beam + 1] = acc[o_beam + 1] + im
            if wp.static(store_taps):
                fir_out[o_path] = wp.int32(yi)
                fir_out[o_path + 1] = wp.int32(yq)
                coeff[o_path] = wp.int32(a)
                coeff[o_path + 1] = wp.int32(b)
                product[o_path] = wp.int32(re)
                product[o_path + 1] = wp.int32(im)

            # advance to n + 1
            acc_a = acc_a + ra1
            acc_b = acc_b + rb1
            tacc = tacc + t1_lo
            if tacc >= one_rs:
                tacc = tacc - one_rs
                m, ph, rem = wp_step(m, ph, rem, dm1, dph1, drem1, two_s, n_ph)
            else:
                m, ph, rem = wp_step(m, ph, rem, dm0, dph0, drem0, two_s, n_ph)
            o_beam = o_beam + 2
            o_path = o_path + 2
            n = n + wp.int64(1)
            i = i + 1
        # Each host thread launches with its own sat array: CPU launches are serial inside, so the
        # atomics only matter on CUDA, and no two host threads ever add to the same counter.
        field = wp.int64(0xFFFF)
        wp.atomic_add(sat, p, wp.int32(n_sat & field))
        wp.atomic_add(sat, prm.n_paths + p, wp.int32((n_sat >> wp.int64(16)) & field))
        wp.atomic_add(sat, 2 * prm.n_paths + p, wp.int32((n_sat >> wp.int64(32)) & field))
        n_beam = wp.int32(n_sat >> wp.int64(48))
        if n_beam > 0:
            wp.atomic_add(sat, 3 * prm.n_paths + j, n_beam)


    @wp.kernel(enable_backward=False)
    def path_kernel(
        x: wp.array(dtype=wp.int64),  # packed input history [stream * x_pitch + m - x_base] (ifproc.fir.pack_iq)
        path_stream: wp.array(dtype=wp.int32),
        beam_ptr: wp.array(dtype=wp.int32),  # paths of beam j: [beam_ptr[j], beam_ptr[j + 1])
        seg_ptr: wp.array(dtype=wp.int32),  # CSR over paths: delay loads that govern the block
        seg_n: wp.array(dtype=wp.int64),
        seg_regs: wp.array(dtype=wp.int64),  # [2 * load + (tau0, tau1)]
        upd_ptr: wp.array(dtype=wp.int32),  # CSR over paths: coefficient loads that govern the block
        upd_n: wp.array(dtype=wp.int64),
        upd_regs: wp.array(dtype=wp.int64),  # [4 * load + (a0, a1, b0, b1)]
        taps: wp.array(dtype=vec8l),  # [phase]
        prm: PathParams,
        acc: wp.array(dtype=wp.int64),  # [(beam * n_out + i) * 2 + iq] exact sums, beams of several paths
        beams: wp.array(dtype=wp.int32),  # [(beam * n_out + i) * 2 + iq]
        fir_out: wp.array(dtype=wp.int32),  # [(path * n_out + i) * 2 + iq], written only if store_taps
        coeff: wp.array(dtype=wp.int32),
        product: wp.array(dtype=wp.int32),
        sat: wp.array(dtype=wp.int32),  # [(fir, coeff, product) * n_paths + path], then [3 * n_paths + beam]
        index_error: wp.array(dtype=wp.int32),  # [1]: set if a window fell outside x (a bug, never data)
    ):
        tid = wp.tid()
        j = tid / prm.n_chunks
        i0 = (tid - j * prm.n_chunks + prm.chunk_offset) * prm.chunk
        i1 = wp.min(i0 + prm.chunk, prm.n_out)
        p0 = beam_ptr[j]
        p1 = beam_ptr[j + 1]
        for p in range(p0, p1):
            mode = SUM_ADD
            if p1 - p0 == 1:
                mode = TO_BEAM
            elif p == p0:
                mode = SUM_FIRST
            _path_run(p, j, i0, i1, mode, x, path_stream, seg_ptr, seg_n, seg_regs, upd_ptr, upd_n, upd_regs, taps,
                      prm, acc, beams, fir_out, coeff, product, sat, index_error)
        if p1 - p0 != 1:
            n_beam = wp.int32(0)
            o = (j * prm.n_out + i0) * 2
            for i in range(i0, i1):
                s_re = wp.int64(0)
                s_im = wp.int64(0)
                if p1 > p0:
                    s_re = acc[o]
                    s_im = acc[o + 1]
                bre, bim, sbm = wp_beam(s_re, s_im, prm.rq_beam)
                beams[o] = wp.int32(bre)
                beams[o + 1] = wp.int32(bim)
                n_beam = n_beam + sbm
                o = o + 2
            if n_beam > 0:
                wp.atomic_add(sat, 3 * prm.n_paths + j, n_beam)

    return path_kernel


# Every variant is defined at import, before any module loads (a later definition would recompile).
PATH_KERNELS = {(swar, taps): _make_path_kernel(swar, taps) for swar in (False, True) for taps in (False, True)}
