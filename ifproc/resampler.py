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
def wp_position(n: wp.int64, tau: wp.int64, r_num: wp.int64, r_den: wp.int64, frac_bits: wp.int64,
                n_phases: wp.int64):
    """Integer form of :func:`position`: P*S = q*S + e with S = R_den * 2**frac_bits, so
    U = q*n_phases + floor((2*e*n_phases + S) / (2*S)), all within int64 (see Config._check_widths)."""
    nr = n * r_num
    q = nr / r_den  # n >= 0: truncation is floor
    r = nr - q * r_den
    s = r_den << frac_bits
    e = (r << frac_bits) - r_den * tau
    uf = floor_div(wp.int64(2) * e * n_phases + s, wp.int64(2) * s)
    whole = floor_div(uf, n_phases)
    return q + whole, uf - whole * n_phases
