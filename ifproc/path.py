"""The fused per-path kernel: stages b1 (delay, position), b2 (FIR), c (coefficient), d (multiply).

Each kernel thread produces a run of consecutive outputs of one path, so that the position, the
delay accumulator and the epoch counter advance by additions (:func:`ifproc.resampler.wp_step`);
the closed forms (with their divisions) run only where a run or a delay segment starts.  The bits
are those of the per-stage reference functions; the stage arithmetic lives in the stage modules.
"""
from __future__ import annotations

import warp as wp

from .cmul import wp_cmul
from .coeff import wp_coeff
from .fir import wp_fir
from .fixed import RequantParams
from .resampler import wp_delay_register, wp_position, wp_step, wp_step_constants

NO_MORE = 2**62  # "no next load" sentinel, beyond every valid sample index


@wp.struct
class PathParams:
    n_lo: wp.int64  # output sample index of element 0
    n_out: wp.int32
    chunk: wp.int32  # outputs per thread
    chunk_offset: wp.int32  # first chunk of this launch (launches from several host threads)
    r_num: wp.int64
    r_den: wp.int64
    frac_bits: wp.int64
    n_phases: wp.int64
    rate_shift: wp.int64
    x_base: wp.int64  # input sample index of x[:, 0]
    period: wp.int64  # coeff_period_samples
    slope_scale: wp.int64  # 2**slope_shift
    store_taps: wp.int32
    rq_fir: RequantParams
    rq_coeff: RequantParams
    rq_product: RequantParams


@wp.kernel(enable_backward=False)
def path_kernel(
    x: wp.array3d(dtype=wp.int32),  # [stream, m - x_base, iq]
    path_stream: wp.array(dtype=wp.int32),
    seg_ptr: wp.array(dtype=wp.int32),  # CSR over paths: delay loads that govern the block
    seg_n: wp.array(dtype=wp.int64),
    seg_regs: wp.array2d(dtype=wp.int64),  # [load, (tau0, tau1)]
    upd_ptr: wp.array(dtype=wp.int32),  # CSR over paths: coefficient loads that govern the block
    upd_n: wp.array(dtype=wp.int64),
    upd_regs: wp.array2d(dtype=wp.int64),  # [load, (a0, a1, b0, b1)]
    taps: wp.array2d(dtype=wp.int32),
    prm: PathParams,
    product: wp.array3d(dtype=wp.int32),  # [path, n - n_lo, iq]
    fir_out: wp.array3d(dtype=wp.int32),  # written only if store_taps
    coeff: wp.array3d(dtype=wp.int32),
    sat: wp.array2d(dtype=wp.int32),  # [stage (fir, coeff, product), path]
    index_error: wp.array(dtype=wp.int32),  # [1]: set if a window fell outside x (a bug, never data)
):
    p, c = wp.tid()
    i0 = (c + prm.chunk_offset) * prm.chunk
    i1 = wp.min(i0 + prm.chunk, prm.n_out)
    s = path_stream[p]
    n_x = wp.int64(x.shape[1])
    n_ph = prm.n_phases
    two_s = prm.r_den * (wp.int64(2) << prm.frac_bits)
    one_rs = wp.int64(1) << prm.rate_shift

    k = seg_ptr[p]
    k_end = seg_ptr[p + 1]
    u = upd_ptr[p]
    u_end = upd_ptr[p + 1]
    n_first = prm.n_lo + wp.int64(i0)
    while k + 1 < k_end and seg_n[k + 1] <= n_first:
        k = k + 1
    while u + 1 < u_end and upd_n[u + 1] <= n_first:
        u = u + 1
    next_seg = wp.int64(NO_MORE)
    if k + 1 < k_end:
        next_seg = seg_n[k + 1]
    next_upd = wp.int64(NO_MORE)
    if u + 1 < u_end:
        next_upd = upd_n[u + 1]
    t = n_first - (n_first / prm.period) * prm.period  # n >= 0
    ra0 = upd_regs[u, 0]
    ra1 = upd_regs[u, 1]
    rb0 = upd_regs[u, 2]
    rb1 = upd_regs[u, 3]

    # delay-segment state, set from the closed forms at the first sample and at each new segment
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
    fresh = int(1)
    n_fir = wp.int32(0)
    n_coeff = wp.int32(0)
    n_prod = wp.int32(0)
    for i in range(i0, i1):
        n = prm.n_lo + wp.int64(i)
        if n >= next_seg:
            k = k + 1
            next_seg = wp.int64(NO_MORE)
            if k + 1 < k_end:
                next_seg = seg_n[k + 1]
            fresh = 1
        if n >= next_upd:
            u = u + 1
            next_upd = wp.int64(NO_MORE)
            if u + 1 < u_end:
                next_upd = upd_n[u + 1]
            ra0 = upd_regs[u, 0]
            ra1 = upd_regs[u, 1]
            rb0 = upd_regs[u, 2]
            rb1 = upd_regs[u, 3]
        if fresh == 1:
            tau1 = seg_regs[k, 1]
            prod = tau1 * (n - seg_n[k])
            tau = wp_delay_register(n, seg_n[k], seg_regs[k, 0], tau1, prm.rate_shift)
            tacc = prod - (prod >> prm.rate_shift) * one_rs
            t1_lo = tau1 - (tau1 >> prm.rate_shift) * one_rs
            m, ph, rem = wp_position(n, tau, prm.r_num, prm.r_den, prm.frac_bits, n_ph)
            dm0, dph0, drem0 = wp_step_constants(tau1, prm.r_num, prm.r_den, prm.frac_bits, n_ph, prm.rate_shift,
                                                 wp.int64(0))
            dm1, dph1, drem1 = wp_step_constants(tau1, prm.r_num, prm.r_den, prm.frac_bits, n_ph, prm.rate_shift,
                                                 wp.int64(1))
            fresh = 0

        j0 = m - wp.int64(3) - prm.x_base
        yi = wp.int64(0)
        yq = wp.int64(0)
        if j0 < wp.int64(0) or j0 + wp.int64(8) > n_x:
            index_error[0] = 1
        else:
            yi, yq, sf = wp_fir(x, s, int(j0), taps, int(ph), prm.rq_fir)
            n_fir = n_fir + sf
        a, b, sc = wp_coeff(ra0, ra1, rb0, rb1, t, prm.slope_scale, prm.rq_coeff)
        re, im, sp = wp_cmul(yi, yq, a, b, prm.rq_product)
        n_coeff = n_coeff + sc
        n_prod = n_prod + sp
        product[p, i, 0] = wp.int32(re)
        product[p, i, 1] = wp.int32(im)
        if prm.store_taps != 0:
            fir_out[p, i, 0] = wp.int32(yi)
            fir_out[p, i, 1] = wp.int32(yq)
            coeff[p, i, 0] = wp.int32(a)
            coeff[p, i, 1] = wp.int32(b)

        # advance to n + 1
        t = t + wp.int64(1)
        if t == prm.period:
            t = wp.int64(0)
        tacc = tacc + t1_lo
        if tacc >= one_rs:
            tacc = tacc - one_rs
            m, ph, rem = wp_step(m, ph, rem, dm1, dph1, drem1, two_s, n_ph)
        else:
            m, ph, rem = wp_step(m, ph, rem, dm0, dph0, drem0, two_s, n_ph)
    # Each host thread launches with its own sat array: CPU launches are serial inside, so the
    # atomics only matter on CUDA, and no two host threads ever add to the same counter.
    wp.atomic_add(sat, 0, p, n_fir)
    wp.atomic_add(sat, 1, p, n_coeff)
    wp.atomic_add(sat, 2, p, n_prod)
