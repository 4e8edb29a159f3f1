"""Stage b1: the delay register and the exact 155/103 resampler position.

For output sample n (103 MS/s) the wanted input position is P(n) = n * R_num/R_den - tau(n) input
samples, tau(n) = tau0 + floor(tau1 * (n - n_eff) / 2**rate_shift) with frac_bits fractional bits.
P is rounded to the phase grid: U = floor(P * n_phases + 1/2); the integer sample is
m = floor(U / n_phases) and the FIR phase is U mod n_phases.  Everything is a closed form in n,
so there is no accumulated drift at any sample index.
"""

from __future__ import annotations

import math
from fractions import Fraction

import warp as wp

from ._warp import floor_div
from .config import Config
from .requant import vec8l


# -- reference ------------------------------------------------------------------------------------
def delay_register(n: int, n_eff: int, tau0: int, tau1: int, cfg: Config) -> int:
    """Delay in input samples with cfg.delay.frac_bits fractional bits, at output sample n >= n_eff."""
    return tau0 + ((tau1 * (n - n_eff)) >> cfg.delay.rate_shift)


def position(n: int, tau: int, cfg: Config) -> tuple[int, int]:
    """(m, phase) for output sample n and delay register value tau, by exact rational arithmetic."""
    r_num, r_den = cfg.rates.ratio
    n_ph = cfg.fir.n_phases
    p = Fraction(n * r_num, r_den) - Fraction(tau, 1 << cfg.delay.frac_bits)
    u = math.floor(p * n_ph + Fraction(1, 2))
    return u // n_ph, u % n_ph


def input_floor(n: int, cfg: Config) -> int:
    """q(n) = floor(n * R_num / R_den): the input sample at or before output sample n with zero delay."""
    r_num, r_den = cfg.rates.ratio
    return n * r_num // r_den


# -- kernel twins -----------------------------------------------------------------------------------
@wp.func
def wp_delay_register(n: wp.int64, n_eff: wp.int64, tau0: wp.int64, tau1: wp.int64, rate_shift: wp.int64) -> wp.int64:
    return tau0 + ((tau1 * (n - n_eff)) >> rate_shift)


@wp.func
def wp_position(n: wp.int64, tau: wp.int64, r_num: wp.int64, r_den: wp.int64, frac_bits: wp.int64, n_phases: wp.int64):
    """Integer form of :func:`position`: P*S = q*S + e with S = R_den * 2**frac_bits, so
    U = q*n_phases + floor((2*e*n_phases + S) / (2*S)), all within int64 (see Config._check_widths).
    Returns (m, phase, rem), rem = (2*e*n_phases + S) mod 2*S: the state :func:`wp_step` advances."""
    nr = n * r_num
    q = nr / r_den  # n >= 0: truncation is floor
    r = nr - q * r_den
    s = r_den * (wp.int64(1) << frac_bits)
    e = r * (wp.int64(1) << frac_bits) - r_den * tau
    num = wp.int64(2) * e * n_phases + s
    uf = floor_div(num, wp.int64(2) * s)
    whole = floor_div(uf, n_phases)
    return q + whole, uf - whole * n_phases, num - uf * wp.int64(2) * s


@wp.func
def wp_step_constants(
    tau1: wp.int64,
    r_num: wp.int64,
    r_den: wp.int64,
    frac_bits: wp.int64,
    n_phases: wp.int64,
    rate_shift: wp.int64,
    carry: wp.int64,
):
    """How (m, phase, rem) advance from output n to n + 1 when tau grows by floor(tau1/2**rate_shift) + carry.

    2*S*U + rem grows by 2*n_phases*(R_num*2**frac_bits - R_den*dtau); split that into whole
    samples, phases and remainder once per delay segment so that each sample step only adds."""
    t1_hi = tau1 >> rate_shift
    d = wp.int64(2) * n_phases * (r_num * (wp.int64(1) << frac_bits) - r_den * (t1_hi + carry))
    two_s = r_den * (wp.int64(2) << frac_bits)
    qd = floor_div(d, two_s)
    dm = floor_div(qd, n_phases)
    return dm, qd - dm * n_phases, d - qd * two_s


@wp.func
def wp_step(
    m: wp.int64,
    ph: wp.int64,
    rem: wp.int64,
    dm: wp.int64,
    dph: wp.int64,
    drem: wp.int64,
    two_s: wp.int64,
    n_phases: wp.int64,
):
    """(m, phase, rem) of output n + 1 from those of n: adds and compares only."""
    rem = rem + drem
    ph = ph + dph
    if rem >= two_s:
        rem = rem - two_s
        ph = ph + wp.int64(1)
    m = m + dm
    if ph >= n_phases:
        ph = ph - n_phases
        m = m + wp.int64(1)
    return m, ph, rem


@wp.func
def wp_state_at(
    n: wp.int64,
    n_eff: wp.int64,
    tau0: wp.int64,
    tau1: wp.int64,
    r_num: wp.int64,
    r_den: wp.int64,
    frac_bits: wp.int64,
    n_phases: wp.int64,
    rate_shift: wp.int64,
):
    """Stepping state at output n of the delay segment loaded at n_eff, by the closed form: (m,
    phase, rem) and the delay accumulator's low part (below 2**rate_shift)."""
    one_rs = wp.int64(1) << rate_shift
    prod = tau1 * (n - n_eff)
    m, ph, rem = wp_position(n, wp_delay_register(n, n_eff, tau0, tau1, rate_shift), r_num, r_den, frac_bits, n_phases)
    return m, ph, rem, prod - (prod >> rate_shift) * one_rs


@wp.func
def wp_segment_steps(
    tau1: wp.int64,
    r_num: wp.int64,
    r_den: wp.int64,
    frac_bits: wp.int64,
    n_phases: wp.int64,
    rate_shift: wp.int64,
):
    """What a delay segment of rate tau1 steps by, for :func:`wp_advance`: the low part of tau1
    (below 2**rate_shift), and the step constants without and with the delay accumulator's
    carry (the state where it starts: :func:`wp_state_at`)."""
    dm0, dph0, drem0 = wp_step_constants(tau1, r_num, r_den, frac_bits, n_phases, rate_shift, wp.int64(0))
    dm1, dph1, drem1 = wp_step_constants(tau1, r_num, r_den, frac_bits, n_phases, rate_shift, wp.int64(1))
    return tau1 - (tau1 >> rate_shift) * (wp.int64(1) << rate_shift), dm0, dph0, drem0, dm1, dph1, drem1


@wp.func
def wp_advance(
    m: wp.int64,
    ph: wp.int64,
    rem: wp.int64,
    tacc: wp.int64,
    t1_lo: wp.int64,
    one_rs: wp.int64,
    two_s: wp.int64,
    n_phases: wp.int64,
    dm0: wp.int64,
    dph0: wp.int64,
    drem0: wp.int64,
    dm1: wp.int64,
    dph1: wp.int64,
    drem1: wp.int64,
):
    """(m, phase, rem, tacc) of output n + 1: the delay accumulator's carry picks the step."""
    tacc = tacc + t1_lo
    if tacc >= one_rs:
        m, ph, rem = wp_step(m, ph, rem, dm1, dph1, drem1, two_s, n_phases)
        return m, ph, rem, tacc - one_rs
    m, ph, rem = wp_step(m, ph, rem, dm0, dph0, drem0, two_s, n_phases)
    return m, ph, rem, tacc


# The positions of a run of outputs inside one delay segment, for the FIR's SIMD lanes (CPU): the
# steps of wp_advance without a branch (the carries of the delay accumulator, the remainder and the
# phase are pseudo-random: a branch on them mispredicts about once per output), in eight int64
# lanes: lane k steps outputs r0 + k * L .. r0 + (k + 1) * L - 1 from its state at the first of them
# (the closed form, wp_state_at, given by the caller; the caller steps what is left of the segment
# after 8 * L).  Output r's position goes to pos[r] as jj + phase * 2**32, jj = m - m_off the
# history index of x[m - 3]; a window outside [m_lo, m_hi] (a bug, never data: validation makes it
# impossible) stores 0, a window in range, and is reported by the return value.  Its own function
# (noinline): inlined into the kernel, the state would live on the stack.  On CUDA the kernel steps
# in its own loop (the body is empty there).
_POSITIONS_SNIPPET = """
#if !defined(__CUDA_ARCH__)
    typedef int64_t v8di __attribute__((vector_size(64)));
    auto run = [=](int64_t* pos) __attribute__((noinline)) -> int {
        v8di vm, vph, vrem, vtacc, vbad = {};
        for (int k = 0; k < 8; k++) {
            vm[k] = lm.c[k];
            vph[k] = lph.c[k];
            vrem[k] = lrem.c[k];
            vtacc[k] = ltacc.c[k];
        }
        for (int i = 0; i < L; i++) {
            v8di in = (vm >= m_lo) & (vm <= m_hi);  // -1 in range, 0 outside
            vbad |= ~in;
            v8di v = ((vm - m_off) + (vph << 32)) & in;
            for (int k = 0; k < 8; k++)
                pos[k * L + i] = v[k];
            vtacc += t1_lo;
            v8di c = vtacc >= one_rs;  // -1 where the accumulator carries
            vtacc -= c & one_rs;
            vrem += drem0 + (c & (drem1 - drem0));
            vph += dph0 + (c & (dph1 - dph0));
            vm += dm0 + (c & (dm1 - dm0));
            v8di cr = vrem >= two_s;
            vrem -= cr & two_s;
            vph -= cr;
            v8di cp = vph >= n_phases;
            vph -= cp & n_phases;
            vm -= cp;
        }
        int64_t bad = 0;
        for (int k = 0; k < 8; k++)
            bad |= vbad[k];
        return bad != 0;
    };
    return run(scr.data + r_pos + r0);
#else
    return 0;
#endif
"""


@wp.func_native(_POSITIONS_SNIPPET)
def wp_positions_run(
    scr: wp.array(dtype=wp.int64),  # positions go to [r_pos + r], r in [r0, r0 + 8 * L)
    r_pos: int,
    r0: int,
    L: int,  # outputs per lane, >= 1
    lm: vec8l,  # lane k's state (m, phase, rem, tacc) at output r0 + k * L (wp_state_at)
    lph: vec8l,
    lrem: vec8l,
    ltacc: vec8l,
    t1_lo: wp.int64,  # the segment's steps (wp_segment_steps)
    one_rs: wp.int64,
    two_s: wp.int64,
    n_phases: wp.int64,
    dm0: wp.int64,
    dph0: wp.int64,
    drem0: wp.int64,
    dm1: wp.int64,
    dph1: wp.int64,
    drem1: wp.int64,
    m_off: wp.int64,  # jj = m - m_off
    m_lo: wp.int64,  # the windows that lie inside the history: m in [m_lo, m_hi]
    m_hi: wp.int64,
) -> int: ...
