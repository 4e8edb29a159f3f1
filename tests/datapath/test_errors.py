"""Bad input gets a clear error naming the field and the value, and changes no state."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ifproc import (
    Config,
    ConfigError,
    DelayConfig,
    Emulator,
    FirConfig,
    Format,
    InputError,
    Rates,
    ReferenceEmulator,
    Requant,
    Topology,
)

SMALL = Config(
    topology=Topology(n_antennas=2, pols=("X", "Y"), n_tunings=1, beams_per_tuning=1),
    rates=Rates(coeff_period_samples=100),
)
NS = SMALL.topology.n_streams


@pytest.fixture(params=[Emulator, ReferenceEmulator], ids=["warp", "reference"])
def emu(request):
    return request.param(SMALL)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"adc": Format(True, 40, 7)}, "adc.bits"),
        ({"adc": Format(True, 8, 70)}, "adc.frac"),
        ({"fir": FirConfig(n_phases=0)}, "fir.n_phases"),
        ({"fir": FirConfig(out=Requant(Format(True, 18, 16), "RND_UP"))}, "fir.out.quantization"),
        ({"fir": FirConfig(out=Requant(Format(True, 18, 16), "RND", "CLAMP"))}, "fir.out.overflow"),
        ({"rates": Rates(fs_in_hz=100, fs_out_hz=155)}, "rates.fs_out_hz"),
        ({"rates": Rates(coeff_period_samples=0)}, "rates.coeff_period_samples"),
        ({"delay": DelayConfig(int_bits=17)}, "delay.int_bits"),
        (
            {"topology": Topology(n_antennas=2, n_tunings=1, beams_per_tuning=1, subsets=((0, 5),))},
            "topology.subsets[0]",
        ),
        ({"topology": Topology(pols=("X", "X"))}, "topology.pols"),
        ({"fir": FirConfig(taps=((1,) * 8,))}, "fir.taps"),
    ],
)
def test_config_errors_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=f"^{field.replace('[', '.').replace(']', '.')}"):
        Config(**kwargs)


def test_widths_beyond_int64_are_rejected():
    from ifproc import CoeffConfig

    with pytest.raises(ConfigError, match=r"coeff\.reg_bits.*62"):
        Config(coeff=CoeffConfig(reg_bits=32, slope_shift=40))
    with pytest.raises(ConfigError, match=r"delay\.int_bits.*resampler position"):
        Config(
            delay=DelayConfig(int_bits=16, frac_bits=24, rate_shift=10),
            fir=FirConfig(n_phases=4096),
            rates=Rates(fs_in_hz=511, fs_out_hz=509),
        )
    with pytest.raises(ConfigError, match=r"adc\.bits, fir\.tap_bits"):
        Config(adc=Format(True, 32, 0), fir=FirConfig(tap_bits=32, tap_frac=16))


def test_toml_unknown_key_and_bad_file(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[fir]\nn_phases = 16\nn_phase = 3\n")
    with pytest.raises(ConfigError, match=r"c.toml: unknown key 'fir.n_phase'"):
        Config.from_toml(str(p))
    p.write_text("[fir]\nn_phases = 'many'\n")
    with pytest.raises(ConfigError, match=r"c.toml: fir.n_phases: 'many'"):
        Config.from_toml(str(p))
    p.write_text("[fir\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        Config.from_toml(str(p))
    with pytest.raises(ConfigError, match="cannot read"):
        Config.from_toml(str(tmp_path / "missing.toml"))
    p.write_bytes(b"[beam]\nbits = '\xe9'\n")
    with pytest.raises(ConfigError, match=r"c\.toml: not UTF-8 text \(byte 15\)"):
        Config.from_toml(str(p))


def test_toml_round_trip(tmp_path):
    cfg = Config(
        topology=Topology(n_antennas=3, n_tunings=2, beams_per_tuning=1, subsets=((0, 2), (1,))),
        beam=Requant(Format(True, 20, 10), "RND_INF", "WRAP"),
    )
    assert Config.from_dict(cfg.to_dict()) == cfg
    p = tmp_path / "c.toml"
    p.write_text(cfg.to_toml())
    assert Config.from_toml(str(p)) == cfg
    p.write_text(Config().to_toml())
    assert Config.from_toml(str(p)) == Config()


def test_bad_shapes_and_dtypes(emu):
    with pytest.raises(InputError, match=r"samples: shape \(3, 10, 2\) must be \(n_streams = 4"):
        emu.process(np.zeros((3, 10, 2), np.int16))
    with pytest.raises(InputError, match="samples: shape"):
        emu.process(np.zeros((NS, 10), np.int16))
    if isinstance(emu, Emulator):
        with pytest.raises(InputError, match="samples: dtype '<f8'"):
            emu.process(np.zeros((NS, 10, 2)))


def test_sample_out_of_adc_range_names_stream_and_index(emu):
    x = np.zeros((NS, 50, 2), np.int16)
    x[2, 17, 1] = 128
    with pytest.raises(InputError, match=r"stream 2 \(antenna 1, pol X, tuning 0\), input sample 17 .*128.* s8.7"):
        emu.process(x)
    assert emu.next_input_sample == 0  # nothing consumed


def test_register_load_errors(emu):
    with pytest.raises(InputError, match=r"tau0 = -1 does not fit u27.16"):
        emu.load_delay(0, 0, -1)
    with pytest.raises(InputError, match=r"a1 = 131072 does not fit s18.31"):
        emu.load_coeff(0, 0, 0, 1 << 17, 0, 0)
    with pytest.raises(InputError, match=r"not on an epoch boundary .*next boundary 200"):
        emu.load_coeff(0, 150, 0, 0, 0, 0)
    with pytest.raises(InputError, match=r"pol 'Z' is not one of"):
        emu.load_delay((0, "Z", 0, 0), 0, 0)
    with pytest.raises(InputError, match=r"path: \(5, 'X', 0, 0\) does not exist"):
        emu.load_delay((5, "X", 0, 0), 0, 0)
    emu.load_delay((1, "Y", 0, 0), 100, 5)
    with pytest.raises(InputError, match=r"antenna 1, pol Y.*out of order \(previous load at 100"):
        emu.load_delay((1, "Y", 0, 0), 100, 6)
    emu.process(np.zeros((NS, 400, 2), np.int16))
    with pytest.raises(InputError, match=r"in the past \(next output sample is 263\)"):
        emu.load_delay(0, 10, 0)


@pytest.mark.parametrize(
    "path, message",
    [
        ((0.0, "X", 0, 0), "the antenna 0.0 is not an integer index"),
        ((True, "X", False, False), "the antenna True is not an integer index"),
        ((0, "X", 0, np.bool_(False)), f"the beam {np.bool_(False)!r} is not an integer index"),
        (1.0, "must be an index or"),
        (np.bool_(True), "must be an index or"),
    ],
)
def test_path_keys_must_be_integers_not_bools_or_floats(emu, path, message):
    with pytest.raises(InputError, match=re.escape(message)):
        emu.load_delay(path, 0, 0)


def test_numpy_integers_are_accepted_where_ints_are(emu):
    """Codes, indices and times from NumPy arrays work and give the same bits as Python ints."""
    ref = type(emu)(SMALL, start_sample=np.int64(0))
    for e, conv in ((emu, int), (ref, np.int64)):
        e.load_delay((conv(1), "Y", np.int32(0), 0), conv(0), conv(5 << 16), conv(3))
        e.load_coeff(np.uint8(0), conv(0), conv(1 << 15), conv(-7), conv(3 << 14), conv(11))
    x = np.random.default_rng(3).integers(-128, 128, size=(NS, 400, 2)).astype(np.int16)
    a, b = emu.process(x), ref.process(x)
    as_list = (lambda v: v.numpy().tolist()) if hasattr(a.beams, "numpy") else list
    assert as_list(a.beams) == as_list(b.beams)
    with pytest.raises(InputError, match=r"tau0 = 1\.5 does not fit"):
        emu.load_delay(0, 400, 1.5)
    with pytest.raises(InputError, match=r"sample index True must be an integer"):
        emu.load_delay(0, True, 0)


def test_delay_beyond_range_fails_the_block_and_keeps_state(emu):
    x = np.ones((NS, 300, 2), np.int16)
    emu.load_delay(0, 0, 2000 << 16, (1 << 17) - 1)
    emu.load_delay(0, 150, 10 << 16, 0)
    emu.load_delay(1, 0, 1, -(1 << 17))  # 1/65536 sample, falling by 1/128 code per sample: negative at n = 129
    with pytest.raises(
        InputError,
        match=r"antenna 1, pol X.*delay register -0.00.* at output sample 129 is outside "
        r"\[0, 2047.99",
    ):
        emu.process(x)
    assert emu.next_input_sample == 0 and emu.next_output_sample == 0
    emu.load_delay(1, 100, 1, 0)  # the fix: hold the delay before it goes negative
    r = emu.process(x)
    assert r.n_samples == emu.outputs_ready(300)


def test_bad_device_and_start():
    with pytest.raises(InputError, match="device: 'tpu'"):
        Emulator(SMALL, device="tpu")
    with pytest.raises(InputError, match="start_sample: -1"):
        Emulator(SMALL, start_sample=-1)
    with pytest.raises(InputError, match="share_fir: 1 must be True or False"):
        Emulator(SMALL, share_fir=1)


def test_int64_samples_are_range_checked_before_narrowing(emu):
    x = np.zeros((NS, 50, 2), np.int64)
    x[1, 3, 0] = 2**32 + 5  # would read as 5 after a 32-bit wrap
    with pytest.raises(InputError, match=r"stream 1 .*input sample 3 .*4294967301"):
        emu.process(x)


@pytest.mark.parametrize(
    "bad, msg",
    [
        (np.zeros((NS, 5, 2), np.float64), "dtype '<f8'"),
        (np.zeros((NS, 5, 2), ">i2"), "dtype '>i2'"),
        ([[[0.5, 1]] * 5] * NS, "value 0.5"),
        ([[[1, 2, 3]] * 5] * NS, "shape"),
        ("abc", "expected an array"),
    ],
)
def test_bad_containers(emu, bad, msg):
    with pytest.raises(InputError, match=msg):
        emu.process(bad)


def test_oversized_block_is_refused_before_allocation():
    class Huge:  # only a shape: the check must come before any data is touched
        shape = (NS, (1 << 30) + 1, 2)
        dtype = type("int16", (), {})

    with pytest.raises(InputError, match="at most 1073741824"):
        ReferenceEmulator(SMALL).process(Huge())


def test_block_beyond_32_bit_kernel_indexing_is_refused_and_keeps_state(monkeypatch):
    """The kernels index flat arrays with int32: a block that would need more elements is refused
    with the figure and the remedy, before anything changes (limit lowered to keep the test small)."""
    import ifproc.datapath.emulator as emulator_mod

    monkeypatch.setattr(emulator_mod, "INDEX_LIMIT", 30_000)
    emu = Emulator(SMALL)
    with pytest.raises(InputError, match=r"elements of input block.*split the input into smaller blocks"):
        emu.process(np.zeros((NS, 9_000, 2), np.int8))
    assert emu.next_input_sample == 0 and emu.next_output_sample == 0
    r = emu.process(np.zeros((NS, 3_000, 2), np.int8))  # a smaller block still goes through
    assert r.n_samples > 0


@given(
    tap_bits=st.integers(-1, 40),
    tap_frac=st.integers(-1, 50),
    n_phases=st.integers(0, 40),
    passband=st.sampled_from([0.5, 0.9, 0.99, 1.0, 1.5]),
    fs_out_hz=st.sampled_from([1, 103_000_000, 155_000_000, 200_000_000]),
    reg_bits=st.integers(1, 40),
    fir_out_bits=st.integers(1, 40),
    beam_bits=st.integers(1, 40),
)
@settings(max_examples=60)
def test_every_accepted_config_builds_both_emulators(
    tap_bits, tap_frac, n_phases, passband, fs_out_hz, reg_bits, fir_out_bits, beam_bits
):
    """What Config accepts, both emulators accept: no failure deferred to the first use."""
    try:
        cfg = Config(
            topology=SMALL.topology,
            rates=Rates(fs_out_hz=fs_out_hz, coeff_period_samples=100),
            fir=FirConfig(
                n_phases=n_phases,
                tap_bits=tap_bits,
                tap_frac=tap_frac,
                passband_fraction=passband,
                out=Requant(Format(True, fir_out_bits, max(0, fir_out_bits - 2))),
            ),
            coeff=SMALL.coeff.__class__(reg_bits=reg_bits, reg_frac=max(0, reg_bits - 2)),
            beam=Requant(Format(True, beam_bits, max(0, beam_bits - 8))),
        )
    except ConfigError:
        assume(False)
    ReferenceEmulator(cfg)
    Emulator(cfg).close()
