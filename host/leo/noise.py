"""Receiver noise for :mod:`host.leo.simulate`: warp's Box-Muller ``randn``, eight samples at a time.

The direct form (:func:`host.leo.simulate.simulate_direct`) draws each component with warp's
``randn`` on its PCG hash, keyed by :func:`noise_key` (``wp.rand_init(seed + 7919 stream, m)``;
randn steps the state twice, u1 then u2; the I component's draw first).  :func:`receiver_noise`
(the fast form's) draws the same values in eight vector lanes (:func:`noise_kernel`): the PCG
steps and the float32 uniforms are randn's, bit for bit (:func:`pcg8`, :func:`unit8`); the log
and the cosine are float64 series rounded to float32 (:func:`log8`, :func:`cos8`) instead of the
C library's logf and cosf, so a value can differ from randn's by a few float32 ulps
(tests/host/leo/test_simulate.py checks it).  Every value is a function of (seed, stream, sample)
alone: the same whatever the thread count or the order of evaluation.
"""

from __future__ import annotations

import math

import warp as wp

from ifproc.datapath import _warp  # noqa: F401  (compiler flags and log level before any kernel loads)

RANDN_EPS = wp.constant(wp.float32(5.96e-8))  # warp's RANDN_EPSILON (native/rand.h): log's argument > 0
TWO_PI_F32 = wp.constant(wp.float32(6.2831855))  # 2.f * M_PI_F, as warp's randn has it
INV_2_24 = wp.constant(wp.float32(1.0 / 16777216.0))
PCG_MUL, PCG_INC, PCG_XMUL = (wp.constant(wp.uint32(v)) for v in (747796405, 2891336453, 277803737))
LANES = 8  # noise samples per vector step: 8 uint32 / float32 lanes, one AVX2 register
NOISE_GROUPS = 256  # LANES-sample groups per kernel thread of noise_kernel
vec8u = wp.types.vector(length=LANES, dtype=wp.uint32)
vec8i = wp.types.vector(length=LANES, dtype=wp.int32)
vec8f = wp.types.vector(length=LANES, dtype=wp.float32)
vec8d = wp.types.vector(length=LANES, dtype=wp.float64)
vec12d = wp.types.vector(length=12, dtype=wp.float64)
vec9d = wp.types.vector(length=9, dtype=wp.float64)


@wp.func
def pcg(state: wp.uint32) -> wp.uint32:
    """warp's PCG hash (native/rand.h, rand_pcg), as a value: randf's state steps through it."""
    b = state * PCG_MUL + PCG_INC
    c = ((b >> ((b >> wp.uint32(28)) + wp.uint32(4))) ^ b) * PCG_XMUL
    return (c >> wp.uint32(22)) ^ c


@wp.func
def pcg8(state: vec8u) -> vec8u:
    """:func:`pcg` on LANES states at once (warp has no vector-by-scalar shift: every operand is a vector)."""
    b = wp.cw_mul(state, vec8u(PCG_MUL)) + vec8u(PCG_INC)
    c = wp.cw_mul((b >> ((b >> vec8u(wp.uint32(28))) + vec8u(wp.uint32(4)))) ^ b, vec8u(PCG_XMUL))
    return (c >> vec8u(wp.uint32(22))) ^ c


@wp.func
def noise_key(seed: wp.int32, stream: wp.int32, m: wp.int32) -> wp.uint32:
    """The state of warp's PCG hash from which the noise of (stream, input sample m) is drawn
    (``wp.rand_init(seed + 7919 stream, m)``; tests/host/leo/test_simulate.py checks the two agree)."""
    key = wp.uint32(seed) + wp.uint32(stream) * wp.uint32(7919)  # unsigned: wraps, never overflows
    return pcg(key + pcg(wp.uint32(m)))


@wp.func
def unit8(state: vec8u) -> vec8f:
    """randf's values of LANES states it has just stepped to: the top 24 bits times 2**-24."""
    return vec8f(state >> vec8u(wp.uint32(8))) * INV_2_24


# Box-Muller's log and cosine in float64 lanes (warp has no vector log or cos, and a scalar call per
# value costs ~26 ns): series whose truncation error is below 1e-12 relative, rounded to float32.
LOG_SERIES = wp.constant(vec9d(*(1.0 / (2 * j + 1) for j in reversed(range(9)))))  # atanh: 1/17 ... 1/1
COS_SERIES = wp.constant(vec12d(*((-1) ** j / math.factorial(2 * j) for j in reversed(range(12)))))  # r**22 ... 1
LN2 = wp.constant(wp.float64(math.log(2.0)))
SQRT2_MANT = wp.constant(wp.uint32(round(math.sqrt(2.0) * 2**23)))  # sqrt(2) as a 24-bit mantissa
PI_HI = wp.constant(wp.float64(math.pi))  # q PI_HI is exact for q = 0, 1, 2
PI_LO = wp.constant(wp.float64(1.2246467991473532e-16))  # pi - PI_HI
INV_PI = wp.constant(wp.float64(1.0 / math.pi))
HALF, ONE, TWO = (wp.constant(wp.float64(v)) for v in (0.5, 1.0, 2.0))


@wp.func
def bit_length8(k: vec8u) -> vec8u:
    """The bit length of each lane (0 for 0), by bisection: warp has no vector count-leading-zeros."""
    one = vec8u(wp.uint32(1))
    n = vec8u(wp.uint32(0))
    t = k
    for j in range(4):
        sh = vec8u(wp.uint32(16 >> j))
        s = wp.cw_mul(wp.min(t >> sh, one), sh)  # sh where t >= 2**sh, else 0
        t = t >> s
        n = n + s
    s = wp.min(t >> one, one)
    return n + s + (t >> s)


@wp.func
def log8(k: vec8u, u: vec8f) -> vec8f:
    """ln u rounded to float32 for randn's log argument u = fl32(k 2**-24 + RANDN_EPS), k < 2**24.

    u = m 2**-e with m in [~0.7, ~1.42) chosen from k's bits (exact scalings), then
    ln m = 2 atanh f, f = (m - 1) / (m + 1): nine terms of the series, a truncation below 1e-12
    for |f| <= 0.172 and below 2e-10 at f = 1/3 (k <= 1, where RANDN_EPS ~ 2**-24 doubles u)."""
    one = vec8u(wp.uint32(1))
    bl = wp.max(bit_length8(k), one)  # k = 0: u = RANDN_EPS, just below 2**-24, like k = 1's
    top = k << (vec8u(wp.uint32(24)) - bl)  # k with its top bit at bit 23
    e = vec8u(wp.uint32(25)) - bl - ((top + vec8u(wp.uint32(1 << 24) - SQRT2_MANT)) >> vec8u(wp.uint32(24)))
    m = wp.cw_mul(vec8d(u), vec8d(one << e))  # u 2**e
    f = wp.cw_div(m - vec8d(ONE), m + vec8d(ONE))
    f2 = wp.cw_mul(f, f)
    p = vec8d(LOG_SERIES[0])
    for j in range(1, 9):
        p = wp.cw_mul(p, f2) + vec8d(LOG_SERIES[j])
    return vec8f(wp.cw_mul(f + f, p) - vec8d(vec8i(e)) * LN2)


@wp.func
def cos8(a: vec8f) -> vec8f:
    """cos a rounded to float32 for randn's cosine argument 0 <= a <= 2 pi (float32).

    a = q pi + r, q the nearest multiple (0, 1, 2), |r| <= pi/2 (pi in two parts, q PI_HI exact),
    then (-1)**q times the cosine series of r: twelve terms ((pi/2)**24 / 24! < 1e-19)."""
    x = vec8d(a)
    q = vec8i(x * INV_PI + vec8d(HALF))  # x >= 0: truncation rounds
    qd = vec8d(q)
    r = (x - qd * PI_HI) - qd * PI_LO
    r2 = wp.cw_mul(r, r)
    c = vec8d(COS_SERIES[0])
    for j in range(1, 12):
        c = wp.cw_mul(c, r2) + vec8d(COS_SERIES[j])
    sign = vec8d(ONE) - vec8d(q & vec8i(1)) * TWO
    return vec8f(wp.cw_mul(sign, c))


@wp.func
def randn8(s1: vec8u, s2: vec8u) -> vec8f:
    """warp's ``randn`` for LANES states, given the two states it steps to: sqrt(-2 ln u1) cos(2 pi u2)
    in float32, u1 = randf + RANDN_EPS, as randn computes it but for the log and the cosine."""
    lg = log8(s1 >> vec8u(wp.uint32(8)), unit8(s1) + vec8f(RANDN_EPS)) * wp.float32(-2.0)
    rad = vec8f(
        wp.sqrt(lg[0]), wp.sqrt(lg[1]), wp.sqrt(lg[2]), wp.sqrt(lg[3]),
        wp.sqrt(lg[4]), wp.sqrt(lg[5]), wp.sqrt(lg[6]), wp.sqrt(lg[7]),
    )  # fmt: skip
    return wp.cw_mul(rad, cos8(wp.cw_mul(unit8(s2), vec8f(TWO_PI_F32))))


@wp.kernel(enable_backward=False)
def noise_kernel(
    seed: wp.int32,
    stream0: wp.int32,  # the antenna's first stream; pol p is stream0 + p * stream_step
    stream_step: wp.int32,
    n_groups: wp.int32,  # LANES-sample groups per plane: the planes hold n_groups * LANES samples
    out: wp.array(dtype=vec8f),  # [(2 p + c) * n_groups + m / LANES]: component c of sample m, pol p
):
    """Warp's ``randn`` (Box-Muller, native/rand.h) for both components c of every sample m and pol
    p of one antenna, drawn as the direct form draws it (:func:`noise_key`; randn steps the state
    twice, u1 then u2; the I component's randn comes first), LANES samples at a time: the PCG steps
    and the uniforms are bit-identical, the log and the cosine are :func:`log8` and :func:`cos8`."""
    p, i = wp.tid()
    g = i * NOISE_GROUPS
    g1 = wp.min(g + NOISE_GROUPS, n_groups)
    key = vec8u(wp.uint32(seed) + wp.uint32(stream0 + p * stream_step) * wp.uint32(7919))  # noise_key's
    m = vec8u(
        wp.uint32(0), wp.uint32(1), wp.uint32(2), wp.uint32(3), wp.uint32(4), wp.uint32(5), wp.uint32(6), wp.uint32(7)
    )
    m = m + vec8u(wp.uint32(g * LANES))
    step = vec8u(wp.uint32(LANES))
    at_i = 2 * p * n_groups
    at_q = at_i + n_groups
    while g < g1:
        s1 = pcg8(pcg8(key + pcg8(m)))  # noise_key, then randf's first step
        s2 = pcg8(s1)
        s3 = pcg8(s2)
        s4 = pcg8(s3)
        out[at_i + g] = randn8(s1, s2)  # whole vectors stored: one store each
        out[at_q + g] = randn8(s3, s4)
        m = m + step
        g = g + 1


def noise_groups(n_in: int) -> int:
    """LANES-sample groups of one plane of :func:`receiver_noise` for n_in samples."""
    return -(-n_in // LANES)


def receiver_noise(
    seed: int, stream0: int, stream_step: int, n_pols: int, n_in: int, device: str = "cpu", out: wp.array | None = None
) -> wp.array:
    """Standard normal noise (n_pols * 2 * noise_groups(n_in) * LANES,) float32 of one antenna,
    planar: component c of sample m of pol p at ``(2 p + c) * noise_groups(n_in) * LANES + m``
    (each plane padded to whole groups); the values of warp's ``randn`` drawn as the direct form
    draws them (:func:`noise_kernel`).

    randn is sqrt(-2 ln u1) cos(a) in float32 with the C library's logf and cosf; here the log and
    the cosine are float64 series rounded to float32, so a value can differ from randn's by the
    two libraries' roundings: a few float32 ulps (measured: at most 3 ulps, 98.5 % of the values
    identical; tests/host/leo/test_simulate.py checks NOISE_ULPS), and an ADC code can differ from the
    direct form's only where a value lies within ~1e-6 LSB of a rounding boundary.

    `out`, if given, is filled and returned instead (an array of that shape and type on `device`,
    e.g. the previous antenna's: :func:`host.leo.simulate.simulate` keeps one per host thread, not one per antenna).
    """
    n_groups = noise_groups(n_in)
    shape = (n_pols * 2 * n_groups * LANES,)
    noise = wp.empty(shape, dtype=wp.float32, device=device) if out is None else out
    if (
        noise.shape != shape
        or noise.dtype != wp.float32
        or not noise.is_contiguous
        or str(noise.device) != str(wp.get_device(device))
    ):
        raise ValueError(
            f"receiver_noise: out is {noise.shape} {noise.dtype} on {noise.device}, not a contiguous {shape} float32"
        )
    lanes = wp.array(ptr=noise.ptr, dtype=vec8f, shape=(n_pols * 2 * n_groups,), device=device, copy=False)  # a view
    wp.launch(
        noise_kernel,
        dim=(n_pols, -(-n_groups // NOISE_GROUPS)),
        inputs=[seed, stream0, stream_step, n_groups, lanes],
        device=device,
    )
    return noise
