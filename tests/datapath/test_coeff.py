"""Coefficient evaluation: the closed form a0*2**s + a1*t equals the FPGA's running accumulator."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from ifproc import CoeffConfig, Config, Format, Overflow, Quantization, Rates, Requant
from ifproc.datapath.coeff import accumulator_epoch, coeff_value


@st.composite
def coeff_setups(draw):
    reg_bits = draw(st.integers(4, 24))
    cc = CoeffConfig(
        reg_bits=reg_bits,
        reg_frac=draw(st.integers(0, reg_bits)),
        slope_bits=draw(st.integers(4, 24)),
        slope_shift=draw(st.integers(0, 20)),
        out=Requant(
            Format(True, draw(st.integers(4, 20)), draw(st.integers(0, 20))),
            draw(st.sampled_from(list(Quantization))),
            draw(st.sampled_from(list(Overflow))),
        ),
    )
    cfg = Config(coeff=cc, rates=Rates(coeff_period_samples=draw(st.integers(1, 3000))))
    c0, c1 = cc.c0_format, cc.c1_format
    regs = tuple(draw(st.integers(f.min_int, f.max_int)) for f in (c0, c1, c0, c1))
    return cfg, regs, draw(st.integers(0, 2**40))


@given(coeff_setups())
def test_closed_form_equals_accumulator(setup):
    cfg, regs, epoch = setup
    period = cfg.rates.coeff_period_samples
    n0 = epoch * period
    acc = accumulator_epoch(regs, period, cfg)
    assert [coeff_value(n0 + t, regs, cfg)[0] for t in range(period)] == acc


def test_registers_hold_and_t_restarts_each_epoch():
    """Without a new load the same registers apply again from t = 0 (a sawtooth, by design)."""
    cfg = Config(rates=Rates(coeff_period_samples=10))
    regs = (1 << 16, 1 << 15, 0, -(1 << 15))  # a = 1 + t/2**16, b = -t/2**16
    assert coeff_value(3, regs, cfg)[0] == coeff_value(13, regs, cfg)[0] == (65539, -3)


def test_saturation_is_counted():
    cfg = Config(rates=Rates(coeff_period_samples=100_000))
    c1max = cfg.coeff.c1_format.max_int
    regs = (cfg.coeff.c0_format.max_int, c1max, cfg.coeff.c0_format.min_int, -c1max - 1)
    (a, b), sat = coeff_value(99_999, regs, cfg)
    assert (a, b, sat) == (cfg.coeff.out.format.max_int, cfg.coeff.out.format.min_int, 2)
    assert coeff_value(0, regs, cfg)[1] == 0
