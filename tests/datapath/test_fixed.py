"""Tests of ifproc.datapath.fixed: formats, requantization and its warp twin.

Three independent checks of the pure-Python reference :func:`requantize`:

* APyTypes (a separate fixed-point library, test-only dependency) for every mode it has:
  the seven ``ap_fixed`` quantization modes and the WRAP / SAT overflow modes, signed formats;
* a definition written here with :class:`fractions.Fraction` and ``math.floor``/``ceil`` for every
  quantization mode and every overflow mode, signed and unsigned (APyTypes has no unsigned type,
  no SAT_ZERO and no SAT_SYM);
* literal examples (Vitis HLS UG1399's documented ones and hand-worked edge cases).

Then the warp kernel twin :func:`wp_requantize` is compared bit for bit with :func:`requantize`,
and the configuration parsing of :class:`Requant` / :class:`Format` is checked.

Every comparison is integer equality; no tolerances.
"""

import math
import random
from fractions import Fraction

import numpy as np
import pytest
import warp as wp
from apytypes import APyFixed
from apytypes import OverflowMode as ApyOverflow
from apytypes import QuantizationMode as ApyQuant
from hypothesis import given, settings
from hypothesis import strategies as st

from ifproc.datapath.fixed import MAX_BITS, Format, Overflow, Quantization, Requant, quantize, requantize
from ifproc.datapath.requant import RequantParams, clamps, requant_params, vec8l, wp_requantize, wp_requantize8
from ifproc.errors import ConfigError

Q = Quantization
O = Overflow  # noqa: E741

# ifproc (Vitis HLS ap_fixed names) -> APyTypes 0.5.1.  Verified by probing APyTypes on the quarter
# grid -3.0 .. 3.0 cast to frac 0 (e.g. -2.5/+2.5: TIES_POS -> -2/3, TIES_ZERO -> -2/2,
# TIES_AWAY -> -3/3, TIES_NEG -> -3/2, TIES_EVEN -> -2/2; -0.25: TO_NEG -> -1, TO_ZERO -> 0) and by
# test_vitis_documented_examples below.  (APyTypes also spells these TRN, TRN_ZERO, RND, ...; the
# TO_*/TIES_* spelling is used so that the mapping is a statement about behaviour, not names.)
APY_QUANT = {
    Q.TRN: ApyQuant.TO_NEG,
    Q.TRN_ZERO: ApyQuant.TO_ZERO,
    Q.RND: ApyQuant.TIES_POS,
    Q.RND_ZERO: ApyQuant.TIES_ZERO,
    Q.RND_INF: ApyQuant.TIES_AWAY,
    Q.RND_MIN_INF: ApyQuant.TIES_NEG,
    Q.RND_CONV: ApyQuant.TIES_EVEN,
}
APY_OVERFLOW = {O.WRAP: ApyOverflow.WRAP, O.SAT: ApyOverflow.SAT}

ALL_Q = list(Quantization)
ALL_O = list(Overflow)


# ---------------------------------------------------------------------------------------------
# Oracles


def _signed_from_bits(pattern: int, bits: int) -> int:
    assert 0 <= pattern < (1 << bits)
    return pattern - (1 << bits) if pattern >> (bits - 1) else pattern


def _apy(v: int, bits_in: int, frac_in: int) -> APyFixed:
    """The signed `bits_in`-bit code `v` with `frac_in` fractional bits, as an APyFixed."""
    assert -(1 << (bits_in - 1)) <= v < (1 << (bits_in - 1))
    return APyFixed(v % (1 << bits_in), int_bits=bits_in - frac_in, frac_bits=frac_in)


def apy_requantize(v, bits_in, frac_in, bits_out, frac_out, q, o) -> int:
    x = _apy(v, bits_in, frac_in)
    if o == O.SAT and frac_out > frac_in and (bits_in - frac_in) + frac_out > 64:
        # APyTypes 0.5.1 bug: a SAT cast that adds fractional bits, with int_bits_in + frac_out > 64
        # (the scaled-up value no longer fits one 64-bit limb), saturates to the wrong end or to 0,
        # e.g. s35.0 max (2**34 - 1) cast to int_bits=-28, frac_bits=30 gives -2 instead of +1.
        # There, scale first (exact: no bits are dropped), then saturate at the same frac.
        x = x.cast(int_bits=max(bits_in - frac_in, 0) + 2, frac_bits=frac_out, overflow=ApyOverflow.WRAP)
    y = x.cast(int_bits=bits_out - frac_out, frac_bits=frac_out, quantization=APY_QUANT[q], overflow=APY_OVERFLOW[o])
    assert y.bits == bits_out
    return _signed_from_bits(y.to_bits(), bits_out)


def apy_quantize_wide(v, bits_in, frac_in, frac_out, q) -> int:
    """APyTypes quantization to `frac_out` with enough integer bits that nothing can overflow."""
    int_bits = max(bits_in - frac_in, 0) + 2
    y = _apy(v, bits_in, frac_in).cast(
        int_bits=int_bits, frac_bits=frac_out, quantization=APY_QUANT[q], overflow=ApyOverflow.WRAP
    )
    return _signed_from_bits(y.to_bits(), int_bits + frac_out)


def def_quantize(v: int, frac_in: int, frac_out: int, q: Quantization) -> int:
    """The value v * 2**-frac_in expressed in units of 2**-frac_out, rounded as `q` says."""
    x = Fraction(v) * Fraction(2) ** (frac_out - frac_in)
    half = Fraction(1, 2)
    if q == Q.TRN:
        return math.floor(x)
    if q == Q.TRN_ZERO:
        return math.floor(x) if x >= 0 else math.ceil(x)
    if q == Q.RND:  # ties toward +inf
        return math.floor(x + half)
    if q == Q.RND_ZERO:  # ties toward zero
        return math.ceil(x - half) if x >= 0 else math.floor(x + half)
    if q == Q.RND_INF:  # ties away from zero
        return math.floor(x + half) if x >= 0 else math.ceil(x - half)
    if q == Q.RND_MIN_INF:  # ties toward -inf
        return math.ceil(x - half)
    if q == Q.RND_CONV:  # ties to even
        lo = math.floor(x)
        d = x - lo
        if d != half:
            return lo + (1 if d > half else 0)
        return lo if lo % 2 == 0 else lo + 1
    raise AssertionError(q)


def def_range(signed: bool, bits: int) -> tuple[int, int]:
    if signed:
        return -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    return 0, 2**bits - 1


def def_overflow(x: int, signed: bool, bits: int, o: Overflow) -> tuple[int, bool]:
    lo, hi = def_range(signed, bits)
    if o == O.SAT_SYM and signed:
        lo = -hi
    if lo <= x <= hi:
        return x, False
    if o in (O.SAT, O.SAT_SYM):
        return min(max(x, lo), hi), True
    if o == O.SAT_ZERO:
        return 0, True
    if o == O.WRAP:  # keep the low `bits` bits of the two's-complement pattern
        low = x & (2**bits - 1)
        return (_signed_from_bits(low, bits) if signed else low), True
    raise AssertionError(o)


def def_requantize(v: int, frac_in: int, rq: Requant) -> tuple[int, bool]:
    f = rq.format
    return def_overflow(def_quantize(v, frac_in, f.frac, rq.quantization), f.signed, f.bits, rq.overflow)


def _rq(signed, bits, frac, q, o) -> Requant:
    rq = Requant(Format(signed, bits, frac), q, o)
    rq.validate("test")
    return rq


# ---------------------------------------------------------------------------------------------
# Literal examples


# Vitis HLS UG1399 "Quantization Modes": ap_fixed<3, 2, MODE, AP_SAT> (1 fractional bit) = x.
VITIS_EXAMPLES = [
    (Q.RND, 1.25, 1.5),
    (Q.RND, -1.25, -1.0),
    (Q.RND_ZERO, 1.25, 1.0),
    (Q.RND_ZERO, -1.25, -1.0),
    (Q.RND_MIN_INF, 1.25, 1.0),
    (Q.RND_MIN_INF, -1.25, -1.5),
    (Q.RND_INF, 1.25, 1.5),
    (Q.RND_INF, -1.25, -1.5),
    (Q.RND_CONV, 0.75, 1.0),
    (Q.RND_CONV, -1.25, -1.0),
    (Q.TRN, 1.25, 1.0),
    (Q.TRN, -1.25, -1.5),
    (Q.TRN_ZERO, 1.25, 1.0),
    (Q.TRN_ZERO, -1.25, -1.0),
]


@pytest.mark.parametrize("q, x, expected", VITIS_EXAMPLES)
def test_vitis_documented_examples(q, x, expected):
    v = int(x * 4)  # exact: 2 fractional bits in
    want = int(expected * 2)
    rq = _rq(True, 3, 1, q, O.SAT)
    assert requantize(v, 2, rq) == (want, False)
    assert apy_requantize(v, 8, 2, 3, 1, q, O.SAT) == want  # pins the APyTypes mapping
    assert def_quantize(v, 2, 1, q) == want  # pins the Fraction definition


# Ties at +-2.5, +-1.5, +-0.5 (input frac 1, output frac 0) for every mode, worked by hand.
TIE_TABLE = {
    #                x2:  -5  -3  -1  1  3  5
    Q.TRN: (-3, -2, -1, 0, 1, 2),
    Q.TRN_ZERO: (-2, -1, 0, 0, 1, 2),
    Q.RND: (-2, -1, 0, 1, 2, 3),
    Q.RND_ZERO: (-2, -1, 0, 0, 1, 2),
    Q.RND_INF: (-3, -2, -1, 1, 2, 3),
    Q.RND_MIN_INF: (-3, -2, -1, 0, 1, 2),
    Q.RND_CONV: (-2, -2, 0, 0, 2, 2),
}


@pytest.mark.parametrize("q", ALL_Q)
def test_tie_table(q):
    got = tuple(quantize(v, 1, q) for v in (-5, -3, -1, 1, 3, 5))
    assert got == TIE_TABLE[q]
    # Non-ties: -1.75 .. 1.75 in quarters never depend on the tie rule for the RND modes.
    if q not in (Q.TRN, Q.TRN_ZERO):
        assert [quantize(v, 2, q) for v in (-7, -5, -3, -1, 1, 3, 5, 7)] == [-2, -1, -1, 0, 0, 1, 1, 2]


def test_shift_non_positive_is_exact_scaling():
    for q in ALL_Q:
        assert quantize(-5, 0, q) == -5
        assert quantize(-5, -3, q) == -40
        assert quantize(7, -1, q) == 14


OVERFLOW_EXAMPLES = [
    # (signed, bits, mode, value, expected code, saturated)
    (True, 4, O.SAT, 8, 7, True),
    (True, 4, O.SAT, -9, -8, True),
    (True, 4, O.SAT, -8, -8, False),
    (True, 4, O.SAT_ZERO, 8, 0, True),
    (True, 4, O.SAT_ZERO, -9, 0, True),
    (True, 4, O.SAT_ZERO, -8, -8, False),
    (True, 4, O.SAT_ZERO, 7, 7, False),
    (True, 4, O.SAT_SYM, -8, -7, True),
    (True, 4, O.SAT_SYM, -7, -7, False),
    (True, 4, O.SAT_SYM, -100, -7, True),
    (True, 4, O.SAT_SYM, 8, 7, True),
    (True, 4, O.SAT_SYM, 7, 7, False),
    (True, 2, O.SAT_SYM, -2, -1, True),
    (True, 2, O.SAT_SYM, 5, 1, True),
    (True, 4, O.WRAP, 8, -8, True),
    (True, 4, O.WRAP, -9, 7, True),
    (True, 4, O.WRAP, 23, 7, True),
    (True, 4, O.WRAP, -8, -8, False),
    (False, 4, O.SAT, -1, 0, True),
    (False, 4, O.SAT, 16, 15, True),
    (False, 4, O.SAT, 15, 15, False),
    (False, 4, O.SAT_SYM, -1, 0, True),
    (False, 4, O.SAT_SYM, 16, 15, True),
    (False, 4, O.SAT_SYM, 0, 0, False),
    (False, 4, O.SAT_ZERO, 16, 0, True),
    (False, 4, O.SAT_ZERO, -3, 0, True),
    (False, 4, O.WRAP, 16, 0, True),
    (False, 4, O.WRAP, -1, 15, True),
    (False, 4, O.WRAP, 17, 1, True),
    (False, 1, O.WRAP, 3, 1, True),
    (False, 1, O.SAT, 2, 1, True),
    (False, 1, O.SAT_SYM, -2, 0, True),
]


@pytest.mark.parametrize("signed, bits, mode, v, code, sat", OVERFLOW_EXAMPLES)
def test_overflow_examples(signed, bits, mode, v, code, sat):
    rq = _rq(signed, bits, 0, Q.TRN, mode)
    assert requantize(v, 0, rq) == (code, sat)
    assert def_overflow(v, signed, bits, mode) == (code, sat)


# ---------------------------------------------------------------------------------------------
# requantize against APyTypes (signed; WRAP and SAT)

apy_q = st.sampled_from(list(APY_QUANT))
apy_o = st.sampled_from(list(APY_OVERFLOW))


def _check_against_apy(v, bits_in, frac_in, bits_out, frac_out, q, o):
    rq = Requant(Format(True, bits_out, frac_out), q, o)
    code, sat = requantize(v, frac_in, rq)
    assert code == apy_requantize(v, bits_in, frac_in, bits_out, frac_out, q, o), (v, rq.describe())
    wide = apy_quantize_wide(v, bits_in, frac_in, frac_out, q)
    lo, hi = def_range(True, bits_out)
    assert sat == (not lo <= wide <= hi), (v, rq.describe(), wide)


@st.composite
def apy_random_case(draw):
    bits_in = draw(st.integers(2, 40))
    frac_in = draw(st.integers(0, 30))
    bits_out = draw(st.integers(2, 32))
    frac_out = draw(st.integers(0, 30))
    v = draw(st.integers(-(1 << (bits_in - 1)), (1 << (bits_in - 1)) - 1))
    return v, bits_in, frac_in, bits_out, frac_out


@settings(max_examples=1500, deadline=None)
@given(apy_random_case(), apy_q, apy_o)
def test_requantize_matches_apytypes_random(case, q, o):
    _check_against_apy(*case, q, o)


@st.composite
def apy_tie_case(draw):
    """Values whose dropped bits are exactly 10..0 (and the neighbours 10..01, 01..1)."""
    frac_out = draw(st.integers(0, 29))
    frac_in = draw(st.integers(frac_out + 1, 30))
    shift = frac_in - frac_out
    bits_in = draw(st.integers(shift + 1, 40))
    kept = bits_in - shift  # signed bits left above the dropped ones
    k = draw(st.integers(-(1 << (kept - 1)), (1 << (kept - 1)) - 1))
    tail = (1 << (shift - 1)) + draw(st.sampled_from([0, 0, 0, -1, 1]))
    v = (k << shift) + tail
    if not -(1 << (bits_in - 1)) <= v < (1 << (bits_in - 1)):
        v = (k << shift) + (1 << (shift - 1))
    bits_out = draw(st.integers(2, 32))
    return v, bits_in, frac_in, bits_out, frac_out


@settings(max_examples=800, deadline=None)
@given(apy_tie_case(), apy_q, apy_o)
def test_requantize_matches_apytypes_ties(case, q, o):
    _check_against_apy(*case, q, o)


def _boundary_values(frac_in: int, signed: bool, bits_out: int, frac_out: int) -> list[int]:
    """Inputs that quantize to (or round across) the ends of the output range and just beyond."""
    lo, hi = def_range(signed, bits_out)
    targets = [lo - 2, lo - 1, lo, lo + 1, hi - 1, hi, hi + 1, hi + 2, 2 * lo, 2 * hi + 2, -1, 0, 1]
    shift = frac_in - frac_out
    out = set()
    for t in targets:
        if shift > 0:
            half = 1 << (shift - 1)
            for tail in {0, 1, half - 1, half, half + 1, 2 * half - 1, -1, -half, -half - 1}:
                out.add((t << shift) + tail)
        else:
            k = -shift
            for d in (-1, 0, 1):
                out.add((t >> k) + d)
    return sorted(out)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 30), st.integers(2, 32), st.integers(0, 30), apy_q, apy_o)
def test_requantize_matches_apytypes_range_extremes(frac_in, bits_out, frac_out, q, o):
    values = _boundary_values(frac_in, True, bits_out, frac_out)
    bits_in = max(max(v.bit_length() for v in values) + 1, 2)
    for v in values:
        _check_against_apy(v, bits_in, frac_in, bits_out, frac_out, q, o)


@settings(max_examples=300, deadline=None)
@given(st.integers(2, 40), st.integers(0, 30), st.integers(2, 32), st.integers(0, 30), apy_q, apy_o)
def test_requantize_matches_apytypes_input_extremes(bits_in, frac_in, bits_out, frac_out, q, o):
    lo, hi = -(1 << (bits_in - 1)), (1 << (bits_in - 1)) - 1
    for v in (lo, lo + 1, hi - 1, hi, -1, 0, 1):
        if lo <= v <= hi:
            _check_against_apy(v, bits_in, frac_in, bits_out, frac_out, q, o)


# ---------------------------------------------------------------------------------------------
# requantize against the Fraction definition (every mode, signed and unsigned)


@st.composite
def formats(draw):
    signed = draw(st.booleans())
    bits = draw(st.integers(2 if signed else 1, MAX_BITS))
    frac = draw(st.integers(0, 48))
    return signed, bits, frac


@st.composite
def value_for(draw, frac_in: int, signed: bool, bits: int, frac: int):
    """Values spread over: near the output range (both sides), exact ties, anything."""
    lo, hi = def_range(signed, bits)
    shift = frac_in - frac
    kind = draw(st.sampled_from(["near", "tie", "any"]))
    if kind == "any":
        return draw(st.integers(-(1 << 90), 1 << 90))
    t = draw(st.integers(lo - 5, hi + 5) | st.integers(2 * lo - 5, 2 * hi + 5) | st.sampled_from([lo, hi]))
    if shift <= 0:
        return (t >> -shift) + draw(st.integers(-1, 1))
    half = 1 << (shift - 1)
    if kind == "tie":
        return (t << shift) + half
    tail = draw(st.integers(0, 2 * half - 1) | st.sampled_from([0, 1, half - 1, half + 1, 2 * half - 1]))
    return (t << shift) + tail


@st.composite
def definition_case(draw):
    signed, bits, frac = draw(formats())
    frac_in = draw(st.integers(0, 64) | st.integers(max(frac - 48, 0), frac + 48))
    v = draw(value_for(frac_in, signed, bits, frac))
    q = draw(st.sampled_from(ALL_Q))
    o = draw(st.sampled_from(ALL_O))
    return v, frac_in, _rq(signed, bits, frac, q, o)


@settings(max_examples=2000, deadline=None)
@given(definition_case())
def test_requantize_matches_definition(case):
    v, frac_in, rq = case
    assert requantize(v, frac_in, rq) == def_requantize(v, frac_in, rq), (v, frac_in, rq.describe())


@settings(max_examples=1000, deadline=None)
@given(st.integers(-(1 << 80), 1 << 80), st.integers(-70, 70), st.sampled_from(ALL_Q))
def test_quantize_matches_definition(v, shift, q):
    # frac_out = 70, frac_in = 70 + shift: the same shift, with only non-negative fracs.
    assert quantize(v, shift, q) == def_quantize(v, 70 + shift, 70, q)


@settings(max_examples=500, deadline=None)
@given(formats(), st.integers(0, 64), st.sampled_from(ALL_Q), st.sampled_from(ALL_O))
def test_requantize_boundaries_match_definition(fmt, frac_in, q, o):
    signed, bits, frac = fmt
    rq = _rq(signed, bits, frac, q, o)
    for v in _boundary_values(frac_in, signed, bits, frac):
        assert requantize(v, frac_in, rq) == def_requantize(v, frac_in, rq), (v, frac_in, rq.describe())


@settings(max_examples=300, deadline=None)
@given(formats(), st.integers(0, 64), st.sampled_from(ALL_Q), st.data())
def test_overflow_mode_relations(fmt, frac_in, q, data):
    """SAT_SYM on unsigned formats is SAT; in range every mode is the identity, without a flag."""
    signed, bits, frac = fmt
    v = data.draw(value_for(frac_in, signed, bits, frac))
    results = {o: requantize(v, frac_in, _rq(signed, bits, frac, q, o)) for o in ALL_O}
    x = def_quantize(v, frac_in, frac, q)
    lo, hi = def_range(signed, bits)
    if not signed:
        assert results[O.SAT_SYM] == results[O.SAT]
    if lo <= x <= hi and not (signed and x == lo):  # SAT_SYM leaves it too
        assert all(r == (x, False) for r in results.values())
    elif signed and x == lo:
        assert results[O.SAT_SYM] == (-hi, True)
    else:
        assert all(r[1] for r in results.values())
        assert results[O.SAT_ZERO] == (0, True)


# ---------------------------------------------------------------------------------------------
# The warp twin against the reference


@wp.kernel(enable_backward=False)
def _requant_kernel(
    values: wp.array(dtype=wp.int64),
    p: RequantParams,
    codes: wp.array(dtype=wp.int64),
    flags: wp.array(dtype=wp.int32),
):
    i = wp.tid()
    c, f = wp_requantize(values[i], p)
    codes[i] = c
    flags[i] = f


def _warp_requantize(values: list[int], frac_in: int, rq: Requant, device: str):
    n = len(values)
    vals = wp.array(np.array(values, dtype=np.int64), dtype=wp.int64, device=device)
    codes = wp.zeros(n, dtype=wp.int64, device=device)
    flags = wp.zeros(n, dtype=wp.int32, device=device)
    wp.launch(_requant_kernel, dim=n, inputs=[vals, requant_params(frac_in, rq), codes, flags], device=device)
    return codes.numpy().tolist(), flags.numpy().tolist()


V_LIMIT = 1 << 60  # |v| < 2**60 for every kernel input


def _warp_values(rng: random.Random, frac_in: int, rq: Requant, n: int) -> list[int]:
    """int64 inputs: near the output range, exact ties, log-uniform magnitudes, extremes."""
    f = rq.format
    shift = frac_in - f.frac
    # Keep |quantize(v)| = |v| * 2**-shift below 2**62 for shift <= 0 (the kernel multiplies).
    limit = V_LIMIT if shift > 0 else 1 << min(60, 62 + shift)
    lo, hi = def_range(f.signed, f.bits)
    out = [0, 1, -1, limit - 1, -(limit - 1)]
    while len(out) < n:
        kind = len(out) % 4
        if kind == 0:
            b = rng.randrange(0, limit.bit_length())
            v = rng.randrange(-(1 << b) + 1, 1 << b)
        else:
            t = rng.choice([rng.randint(lo - 3, hi + 3), rng.choice([lo - 1, lo, lo + 1, hi - 1, hi, hi + 1])])
            if shift <= 0:
                v = (t >> -shift) + rng.randint(-1, 1)
            else:
                half = 1 << (shift - 1)
                tail = half if kind == 2 else rng.choice([rng.randrange(2 * half), half - 1, half + 1, 0])
                if not -limit < (t << shift) + tail < limit:  # the range scaled up does not fit: any t that does
                    t_max = (limit >> shift) - 1
                    t = rng.randint(-t_max, t_max - 1)
                v = (t << shift) + tail
        if -limit < v < limit:
            out.append(v)
    return out[:n]


def _compare_warp(frac_in: int, rq: Requant, seed: int, n: int, device: str = "cpu"):
    values = _warp_values(random.Random(seed), frac_in, rq, n)
    codes, flags = _warp_requantize(values, frac_in, rq, device)
    for v, c, fl in zip(values, codes, flags):
        ref = requantize(v, frac_in, rq)
        assert (c, bool(fl)) == ref, (v, frac_in, rq.describe(), (c, fl), ref)
        assert fl in (0, 1)


@st.composite
def warp_case(draw):
    signed, bits, frac = draw(formats())
    q = draw(st.sampled_from(ALL_Q))
    o = draw(st.sampled_from(ALL_O))
    frac_in = draw(st.integers(0, 48))
    return frac_in, _rq(signed, bits, frac, q, o)


@settings(max_examples=150, deadline=None)
@given(warp_case(), st.integers(0, 2**32 - 1))
def test_warp_requantize_matches_reference(case, seed):
    frac_in, rq = case
    _compare_warp(frac_in, rq, seed, 2000, "cpu")


def _devices():
    devs = ["cpu"]
    if wp.get_cuda_device_count() > 0:
        devs.append("cuda:0")
    return devs


@pytest.mark.parametrize("device", _devices())
def test_warp_requantize_every_mode(device):
    """Every quantization x overflow x signedness, at shifts -48, -1, 0, 1, 3, 30, 48."""
    rng = random.Random(1234)
    for signed in (True, False):
        for q in ALL_Q:
            for o in ALL_O:
                for frac_in, bits, frac in (
                    (0, 32, 48),
                    (5, 8, 6),
                    (4, 6, 4),
                    (4, 5, 3),
                    (12, 16, 9),
                    (30, 2 if signed else 1, 0),
                    (48, 32, 0),
                ):
                    _compare_warp(frac_in, _rq(signed, bits, frac, q, o), rng.getrandbits(32), 400, device)


@wp.kernel(enable_backward=False)
def _requant8_kernel(
    values: wp.array(dtype=vec8l),
    p: RequantParams,
    codes: wp.array(dtype=vec8l),
    masks: wp.array(dtype=vec8l),
):
    i = wp.tid()
    c, m = wp_requantize8(values[i], p)
    codes[i] = c
    masks[i] = m


@pytest.mark.parametrize("device", _devices())
def test_lane_requantize_matches_reference_where_it_applies(device):
    """wp_requantize8 (eight lanes) == requantize for every quantization mode under SAT and SAT_SYM
    without fraction growth (ifproc.datapath.requant.clamps), on ties of both signs, the format ends, min_int
    under SAT_SYM and shift 0; the mask is -1 exactly where the value saturated."""
    rng = random.Random(77)
    checked = 0
    for q in ALL_Q:
        for o in (Overflow.SAT, Overflow.SAT_SYM):
            for frac_in, bits, frac in ((5, 8, 5), (5, 8, 4), (12, 16, 9), (30, 2, 0), (48, 32, 16), (20, 18, 16)):
                rq = _rq(True, bits, frac, q, o)
                p = requant_params(frac_in, rq)
                assert clamps(p)
                values = _warp_values(rng, frac_in, rq, 800)
                vals = wp.array(np.array(values, dtype=np.int64).reshape(-1, 8), dtype=vec8l, device=device)
                codes = wp.zeros(len(values) // 8, dtype=vec8l, device=device)
                masks = wp.zeros(len(values) // 8, dtype=vec8l, device=device)
                wp.launch(_requant8_kernel, dim=len(values) // 8, inputs=[vals, p, codes, masks], device=device)
                for v, c, m in zip(values, codes.numpy().reshape(-1).tolist(), masks.numpy().reshape(-1).tolist()):
                    assert (c, m == -1) == requantize(v, frac_in, rq) and m in (0, -1), (v, rq.describe(), c, m)
                    checked += 1
    assert checked == len(ALL_Q) * 2 * 6 * 800
    assert not clamps(requant_params(4, _rq(True, 8, 6, Quantization.RND, Overflow.SAT)))  # fraction grows
    assert not clamps(requant_params(8, _rq(True, 8, 6, Quantization.RND, Overflow.WRAP)))


# ---------------------------------------------------------------------------------------------
# Parsing and validation


def test_requant_parses_mode_names():
    rq = Requant(Format(True, 18, 17), "RND_CONV", "AP_SAT")
    rq.validate("fir.out")
    assert rq.quantization is Q.RND_CONV and rq.overflow is O.SAT
    rq = Requant(Format(False, 8, 0), " ap_trn_zero ", "sat_sym")
    rq.validate("x")
    assert rq.quantization is Q.TRN_ZERO and rq.overflow is O.SAT_SYM
    rq = Requant(Format(True, 8, 0), Q.RND_MIN_INF, O.WRAP)
    rq.validate("x")
    assert rq.quantization is Q.RND_MIN_INF and rq.overflow is O.WRAP
    assert Requant(Format(True, 8, 0)).quantization is Q.RND_CONV


@pytest.mark.parametrize(
    "q, o, field, bad",
    [
        ("ROUND", "SAT", "beam.quantization", "'ROUND'"),
        ("AP_RND_CONVERGENT", "SAT", "beam.quantization", "'AP_RND_CONVERGENT'"),
        ("RND", "CLAMP", "beam.overflow", "'CLAMP'"),
        ("RND", "AP_WRAP_SM", "beam.overflow", "'AP_WRAP_SM'"),
        (O.SAT, "SAT", "beam.quantization", "Overflow.SAT"),  # an enum of the wrong kind
        ("RND", None, "beam.overflow", "None"),
    ],
)
def test_requant_rejects_bad_mode(q, o, field, bad):
    rq = Requant(Format(True, 16, 15), q, o)
    with pytest.raises(ConfigError) as ei:
        rq.validate("beam")
    msg = str(ei.value)
    assert msg.startswith(field + ":"), msg
    assert bad in msg, msg


@pytest.mark.parametrize(
    "fmt, field, bad",
    [
        (Format(True, 1, 0), "f.bits", "1"),
        (Format(True, 0, 0), "f.bits", "0"),
        (Format(False, 0, 0), "f.bits", "0"),
        (Format(True, 33, 0), "f.bits", "33"),
        (Format(False, 33, 0), "f.bits", "33"),
        (Format(True, True, 0), "f.bits", "True"),
        (Format(True, 16.0, 0), "f.bits", "16.0"),
        (Format(True, 16, -1), "f.frac", "-1"),
        (Format(True, 16, 49), "f.frac", "49"),
        (Format(False, 16, 1.5), "f.frac", "1.5"),
        (Format(1, 16, 0), "f.signed", "1"),
    ],
)
def test_format_rejects_out_of_range(fmt, field, bad):
    with pytest.raises(ConfigError) as ei:
        fmt.validate("f")
    msg = str(ei.value)
    assert msg.startswith(field + ":"), msg
    assert bad in msg, msg


def test_requant_validate_names_format_field():
    with pytest.raises(ConfigError, match=r"^cfg\.beam\.format\.bits: 40"):
        Requant(Format(True, 40, 0), "RND", "SAT").validate("cfg.beam")


@pytest.mark.parametrize("fmt", [Format(True, 2, 0), Format(False, 1, 0), Format(True, 32, 48), Format(False, 32, 0)])
def test_format_accepts_limits(fmt):
    fmt.validate("f")
    lo, hi = def_range(fmt.signed, fmt.bits)
    assert (fmt.min_int, fmt.max_int) == (lo, hi)
    assert fmt.contains(lo) and fmt.contains(hi) and not fmt.contains(lo - 1) and not fmt.contains(hi + 1)
