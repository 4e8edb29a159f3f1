/* A scalar C model of one signal path: what an FPGA team would write as its own bit-true model.
 *
 * The chain of ifproc's default configuration, stage by stage as docs/fixed-point.md specifies it:
 * delay register, resampler position (stepped by additions, the closed form where a delay segment
 * starts), 8-tap polyphase FIR, FIR requantization, coefficient accumulators a0 + a1 t, complex
 * multiply, product requantization, beam requantization (a beam of one path).  The formats come in
 * as -D constants, written by benchmarks/bench_cores.py from ifproc's Config (requantization points
 * that clamp, fraction not growing: the default's); the compiler flags are -O3 -march=native.
 * benchmarks/bench_cores.py checks its output bit for bit against ifproc's reference model.
 */
#include <stdint.h>

#define RQ(v, P, sat)                                                                                 \
    ({                                                                                                \
        int64_t v_ = (v);                                                                             \
        int64_t x_ = (v_ + (v_ < 0 ? P##_BIAS_NEG : P##_BIAS_POS) + ((v_ >> P##_SHIFT) & P##_PARITY)) \
                     >> P##_SHIFT;                                                                    \
        if (x_ < P##_LO) { x_ = P##_LO; (sat)++; }                                                    \
        else if (x_ > P##_HI) { x_ = P##_HI; (sat)++; }                                               \
        x_;                                                                                           \
    })

static inline int64_t floor_div(int64_t a, int64_t b) {
    int64_t q = a / b;
    return q * b > a ? q - 1 : q;
}

/* Beams of one path for outputs n_lo .. n_lo + n_out - 1.
 *   x       input samples (I, Q) int8, x[2 * (m - x_base) + iq] for input sample m
 *   dly     delay records (n, tau0, tau1), n_dly of them, sorted by n, the first at or before n_lo
 *   cof     coefficient records (n, a0, a1, b0, b1), likewise
 *   taps    [phase][8] FIR taps
 *   out     (I, Q) int32 pairs
 *   sat     saturated components per point (fir, coeff, product, beam), added to
 */
void chain(const int8_t *x, int64_t x_base, int64_t n_lo, int64_t n_out, const int64_t *dly, int64_t n_dly,
           const int64_t *cof, int64_t n_cof, const int32_t *taps, int32_t *out, int64_t *sat) {
    const int64_t two_s = (int64_t)R_DEN * (2LL << FRAC_BITS), one_rs = 1LL << RATE_SHIFT;
    int64_t k = 0, u = 0, next_seg = n_lo, next_epoch = n_lo;
    int64_t m = 0, ph = 0, rem = 0, tacc = 0, t1_lo = 0, dm[2] = {0}, dph[2] = {0}, drem[2] = {0};
    int64_t acc_a = 0, acc_b = 0, a1 = 0, b1 = 0, s_fir = 0, s_coeff = 0, s_prod = 0, s_beam = 0;
    for (int64_t i = 0; i < n_out; i++) {
        int64_t n = n_lo + i;
        if (n >= next_seg) { /* a delay segment starts: the closed form, and the per-sample steps */
            while (k + 1 < n_dly && dly[3 * (k + 1)] <= n) k++;
            next_seg = k + 1 < n_dly ? dly[3 * (k + 1)] : INT64_MAX;
            int64_t n_eff = dly[3 * k], tau0 = dly[3 * k + 1], tau1 = dly[3 * k + 2];
            int64_t prod = tau1 * (n - n_eff), tau = tau0 + (prod >> RATE_SHIFT);
            int64_t nr = n * R_NUM, q = nr / R_DEN, r = nr - q * R_DEN, s = (int64_t)R_DEN << FRAC_BITS;
            int64_t num = 2 * (r * (1LL << FRAC_BITS) - (int64_t)R_DEN * tau) * N_PHASES + s;
            int64_t uf = floor_div(num, 2 * s), whole = floor_div(uf, N_PHASES);
            m = q + whole;
            ph = uf - whole * N_PHASES;
            rem = num - uf * 2 * s;
            tacc = prod - (prod >> RATE_SHIFT) * one_rs;
            t1_lo = tau1 - (tau1 >> RATE_SHIFT) * one_rs;
            for (int c = 0; c < 2; c++) {
                int64_t d = 2LL * N_PHASES * ((int64_t)R_NUM * (1LL << FRAC_BITS) - (int64_t)R_DEN * ((tau1 >> RATE_SHIFT) + c));
                int64_t qd = floor_div(d, two_s);
                dm[c] = floor_div(qd, N_PHASES);
                dph[c] = qd - dm[c] * N_PHASES;
                drem[c] = d - qd * two_s;
            }
        }
        if (n >= next_epoch) { /* a coefficient epoch (or the block) starts */
            while (u + 1 < n_cof && cof[5 * (u + 1)] <= n) u++;
            int64_t t = n % COEFF_PERIOD;
            next_epoch = n - t + COEFF_PERIOD;
            a1 = cof[5 * u + 2];
            b1 = cof[5 * u + 4];
            acc_a = cof[5 * u + 1] * (1LL << SLOPE_SHIFT) + a1 * t;
            acc_b = cof[5 * u + 3] * (1LL << SLOPE_SHIFT) + b1 * t;
        }
        /* FIR: every sum fits 32 bits (ifproc.datapath.fir.swar_ok) */
        const int8_t *w = x + 2 * (m - 3 - x_base);
        const int32_t *h = taps + 8 * ph;
        int32_t si = 0, sq = 0;
        for (int j = 0; j < 8; j++) {
            si += h[j] * w[2 * j];
            sq += h[j] * w[2 * j + 1];
        }
        int64_t yi = RQ(si, FIR, s_fir), yq = RQ(sq, FIR, s_fir);
        int64_t a = RQ(acc_a, COEFF, s_coeff), b = RQ(acc_b, COEFF, s_coeff);
        int64_t re = RQ(yi * a - yq * b, PROD, s_prod), im = RQ(yi * b + yq * a, PROD, s_prod);
        out[2 * i] = (int32_t)RQ(re, BEAM, s_beam);
        out[2 * i + 1] = (int32_t)RQ(im, BEAM, s_beam);
        acc_a += a1;
        acc_b += b1;
        /* the next position: the delay accumulator's carry picks the step */
        tacc += t1_lo;
        int c = tacc >= one_rs;
        tacc -= c ? one_rs : 0;
        rem += drem[c];
        ph += dph[c];
        if (rem >= two_s) { rem -= two_s; ph++; }
        m += dm[c];
        if (ph >= N_PHASES) { ph -= N_PHASES; m++; }
    }
    sat[0] += s_fir;
    sat[1] += s_coeff;
    sat[2] += s_prod;
    sat[3] += s_beam;
}
