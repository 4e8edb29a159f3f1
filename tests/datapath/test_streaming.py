"""Streaming: state persists between calls; bits never depend on block sizes or kernel chunking."""

from __future__ import annotations

import itertools
import random
import time

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ifproc.datapath.emulator as emulator_mod
from ifproc import Config, DelayConfig, Emulator, Rates, Topology

# The runs are on chain.cfg: ATA default widths on a small topology with short epochs, several
# loads inside each run.
N_IN = 6000


def _scenario(chain, seed: int, start: int = 0):
    rng = random.Random(seed)
    emu = Emulator(chain.cfg, start)
    n_hi = emu.outputs_ready(emu.next_input_sample + N_IN)
    delays, coeffs = chain.random_loads(chain.cfg, start, n_hi, rng, n_delay_loads=5)
    return rng, delays, coeffs, chain.random_samples(chain.cfg, N_IN, rng)


@given(splits=st.lists(st.integers(0, N_IN), max_size=12).map(sorted))
def test_block_size_invariance(chain, splits):
    _, delays, coeffs, x = _scenario(chain, 7)
    whole = Emulator(chain.cfg)
    chain.apply_loads(whole, delays, coeffs)
    want = chain.run_blocks(whole, x, [])
    cut = Emulator(chain.cfg)
    chain.apply_loads(cut, delays, coeffs)
    got = chain.run_blocks(cut, x, splits)
    for k in ("beams", "resampler", "fir", "coeff", "product"):
        assert np.array_equal(got[k], want[k]), k
    for k in want["saturation"]:
        assert np.array_equal(got["saturation"][k], want["saturation"][k])
    assert cut.saturation_totals == whole.saturation_totals


def test_chunk_size_does_not_change_bits(chain, monkeypatch):
    _, delays, coeffs, x = _scenario(chain, 11)
    results = []
    for chunk in (4096, 1, 37):
        monkeypatch.setattr(emulator_mod, "CHUNK_SAMPLES", chunk)
        emu = Emulator(chain.cfg)
        chain.apply_loads(emu, delays, coeffs)
        results.append(chain.run_blocks(emu, x, [N_IN // 3]))
    for r in results[1:]:
        for k in ("beams", "resampler", "fir", "coeff", "product"):
            assert np.array_equal(r[k], results[0][k]), k


def test_thread_count_does_not_change_bits(chain, monkeypatch):
    """Host threads 1, 2, 3 and 5 on runs of 64 outputs (every block split, parts of both kernels
    meeting at the barrier, more threads than cores): the same bits and saturation counts."""
    _, delays, coeffs, x = _scenario(chain, 12)
    monkeypatch.setattr(emulator_mod, "CHUNK_SAMPLES", 64)
    results = []
    for n_threads in (1, 2, 3, 5):
        emu = Emulator(chain.cfg, n_threads=n_threads)
        chain.apply_loads(emu, delays, coeffs)
        for taps in (True, False):
            results.append(
                chain.run_blocks(
                    emu, x[:, (0 if taps else N_IN // 2) : (N_IN // 2 if taps else N_IN)], [N_IN // 5], taps=taps
                )
            )
        emu.close()
    for r in results[2:]:
        want = results[0] if "fir" in r else results[1]
        for k in ("beams", "resampler", "fir", "coeff", "product") if "fir" in r else ("beams",):
            assert np.array_equal(r[k], want[k]), k
        for k in want["saturation"]:
            assert np.array_equal(r["saturation"][k], want["saturation"][k]), k


def test_default_widths_against_reference_at_large_index(chain):
    """ATA widths, a start beyond 2**41, loads updated while the stream runs."""
    start = 2**41 + 103 * 5 + 1
    _rng, delays, coeffs, x = _scenario(chain, 3, start)
    x = x[:, :1500]
    emu, ref = chain.both(chain.cfg, start)
    n_hi = emu.outputs_ready(emu.next_input_sample + 1500)
    chain.apply_loads(emu, [d for d in delays if d[1] < n_hi], [c for c in coeffs if c[1] < n_hi])
    chain.apply_loads(ref, [d for d in delays if d[1] < n_hi], [c for c in coeffs if c[1] < n_hi])
    got = chain.run_blocks(emu, x, [700])
    want = chain.run_blocks(ref, x, [200, 1200])
    for k in ("beams", "resampler", "fir", "coeff", "product"):
        assert np.array_equal(got[k], want[k]), k
    assert got["beams"].shape == (chain.cfg.topology.n_beams, n_hi - start, 2)
    assert np.any(got["beams"] != 0)


def test_outputs_depend_only_on_total_inputs(chain):
    emu = Emulator(chain.cfg)
    assert emu.outputs_ready(0) == 0
    readies = [emu.outputs_ready(m) for m in range(0, 2000)]
    assert readies == sorted(readies)
    # output n needs input q(n) + 5
    for m in range(6, 2000, 97):
        n_hi = emu.outputs_ready(m)
        assert (n_hi - 1) * 155 // 103 + 5 <= m - 1 < n_hi * 155 // 103 + 5


def test_empty_blocks_and_next_indices(chain):
    emu = Emulator(chain.cfg)
    r = emu.process(np.zeros((chain.cfg.topology.n_streams, 0, 2), np.int16))
    assert r.n_samples == 0 and r.beams.shape == (chain.cfg.topology.n_beams, 0, 2)
    r = emu.process(np.zeros((chain.cfg.topology.n_streams, 3, 2), np.int16))
    assert r.n_samples == 0 and emu.next_input_sample == 3
    r = emu.process(np.zeros((chain.cfg.topology.n_streams, 155, 2), np.int16))
    assert r.first_sample == 0 and r.n_samples == emu.next_output_sample == emu.outputs_ready(158)


def test_stepping_equals_closed_form_over_long_runs_at_extreme_rates(chain, monkeypatch):
    """A run of 4096 outputs per kernel thread advances the position by additions; one output per
    thread evaluates the closed form every time.  Coarse delay codes (1/16 sample, so every carry of
    the rate accumulator moves the position) and extreme rates (up to 0.03 samples per output
    sample: hundreds of samples over the run), 60k outputs: same bits."""
    cfg = Config(
        topology=Topology(n_antennas=2, pols=("X",), n_tunings=1, beams_per_tuning=1),
        rates=Rates(coeff_period_samples=7919),
        delay=DelayConfig(frac_bits=4, rate_bits=8, rate_shift=8),
    )
    r1 = cfg.delay.tau1_format
    n_in = 91_000
    rng = random.Random(5)
    x = chain.random_samples(cfg, n_in, rng)
    out = []
    for chunk in (4096, 1):
        monkeypatch.setattr(emulator_mod, "CHUNK_SAMPLES", chunk)
        emu = Emulator(cfg)
        emu.load_delay(0, 0, 10 << 4, r1.max_int)  # rising from near zero
        emu.load_delay(1, 0, 2040 << 4, r1.min_int)  # falling from near the top
        emu.load_delay(1, 30_001, (1700 << 4) + 5, r1.max_int // 3)  # turn around mid-run
        for p in range(2):
            for n in range(0, 61_000, 7919):
                emu.load_coeff(p, n, 20000, -5000, -3000, 7000)
        out.append(chain.run_blocks(emu, x, [40_000]))
    for k in ("beams", "resampler", "fir", "coeff", "product"):
        assert np.array_equal(out[0][k], out[1][k]), k


def test_failing_part_raises_without_hanging_and_keeps_state(chain, monkeypatch):
    """A launch that fails on a pool thread: process() re-raises it (the part waiting at the
    barrier is released), changes no state, and the emulator works afterwards."""
    import threading

    import warp as wp

    _, delays, coeffs, x = _scenario(chain, 13)
    monkeypatch.setattr(emulator_mod, "CHUNK_SAMPLES", 64)
    emu = Emulator(chain.cfg, n_threads=2)
    chain.apply_loads(emu, delays, coeffs)
    real_launch = wp.launch

    def failing(kernel, *args, **kwargs):
        if threading.current_thread().name.startswith("ThreadPoolExecutor"):  # part 1 only
            raise RuntimeError("boom")
        return real_launch(kernel, *args, **kwargs)

    monkeypatch.setattr(emulator_mod.wp, "launch", failing)
    outcome = []
    t = threading.Thread(target=lambda: outcome.append(_raises(lambda: emu.process(x[:, :3000]))), daemon=True)
    t.start()
    t.join(timeout=60)
    assert not t.is_alive() and outcome == ["boom"]
    assert emu.next_input_sample == 0 and emu.next_output_sample == 0
    monkeypatch.setattr(emulator_mod.wp, "launch", real_launch)
    got = chain.run_blocks(emu, x, [N_IN // 2])
    ref = Emulator(chain.cfg, n_threads=1)
    chain.apply_loads(ref, delays, coeffs)
    want = chain.run_blocks(ref, x, [])
    for k in ("beams", "resampler", "fir", "coeff", "product"):
        assert np.array_equal(got[k], want[k]), k


def _raises(fn):
    try:
        fn()
    except RuntimeError as e:
        return str(e)
    return None


def test_process_after_close_and_from_two_threads(chain, monkeypatch):
    """After close() the emulator runs its parts on the calling thread, still stage by stage (same
    bits); a second process() while one runs is refused with an InputError."""
    import threading

    from ifproc import InputError

    _, delays, coeffs, x = _scenario(chain, 14)
    monkeypatch.setattr(emulator_mod, "CHUNK_SAMPLES", 64)
    closed = Emulator(chain.cfg, n_threads=3)
    closed.close()
    one = Emulator(chain.cfg, n_threads=1)
    for e in (closed, one):
        chain.apply_loads(e, delays, coeffs)
    got, want = chain.run_blocks(closed, x, [N_IN // 3]), chain.run_blocks(one, x, [N_IN // 3])
    for k in ("beams", "resampler", "fir", "coeff", "product"):
        assert np.array_equal(got[k], want[k]), k

    busy = Emulator(chain.cfg, n_threads=2)
    inside = threading.Event()
    real = busy._compute

    def slow(*args, **kwargs):
        inside.set()
        time.sleep(0.3)
        return real(*args, **kwargs)

    monkeypatch.setattr(busy, "_compute", slow)
    t = threading.Thread(target=lambda: busy.process(x[:, :1000]), daemon=True)
    t.start()
    assert inside.wait(30)
    with pytest.raises(InputError, match="already processing a block"):
        busy.process(x[:, :1000])
    t.join(30)
    assert busy.next_input_sample == 1000  # the first call went through


@pytest.mark.parametrize("n_threads", [1, 2])
def test_bad_input_skips_the_path_kernel(chain, monkeypatch, n_threads):
    """Input outside the ADC format is found as it is appended: the launch part that appended it
    runs no path work on it (one thread: no path kernel at all), the error names the sample, and
    nothing changes."""
    import warp as wp

    from ifproc import InputError

    emu = Emulator(chain.cfg, n_threads=n_threads)
    launched = []
    real_launch = wp.launch

    def spy(kernel, *args, **kwargs):
        launched.append(kernel.key)
        return real_launch(kernel, *args, **kwargs)

    monkeypatch.setattr(emulator_mod.wp, "launch", spy)
    x = np.zeros((chain.cfg.topology.n_streams, 20_000, 2), np.int16)
    x[1, 12_345, 0] = 200  # the ADC is 8 bits
    with pytest.raises(InputError, match=r"stream 1 .*block offset 12345"):
        emu.process(x)
    assert launched.count("append_kernel") == n_threads
    assert len(launched) - n_threads == n_threads - 1  # the part with the bad sample launched no path kernel
    assert emu.next_input_sample == 0


@given(
    ratio=st.sampled_from([(155, 103), (2, 1), (40, 1), (511, 1)]),
    int_bits=st.integers(1, 11),
    n_threads=st.integers(2, 5),
    n_in=st.integers(0, 300_000),
    n_lo=st.integers(0, 10**6),
)
def test_launch_parts_append_every_column(ratio, int_bits, n_threads, n_in, n_lo):
    """The parts' column ranges (Emulator._part_columns) start at column 0, end at the last and
    leave no gap, also where the rate ratio leaves input that no output reads between two parts."""
    cfg = Config(
        topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
        rates=Rates(fs_in_hz=ratio[0] * 10**6, fs_out_hz=ratio[1] * 10**6, coeff_period_samples=1000),
        delay=DelayConfig(int_bits=int_bits),
    )
    emu = Emulator(cfg, n_threads=n_threads)
    x_base = emu._history_base(n_lo)
    n_out = max(0, emu.outputs_ready(x_base + n_in) - n_lo)
    chunk = emu._block_chunk(n_out)
    cols = emu._part_columns(emu._split(n_out, chunk), chunk, n_lo, n_out, x_base, n_in)
    assert cols[0][0] == 0 and cols[-1][1] == n_in
    assert all(b[0] <= a[1] for a, b in itertools.pairwise(cols))


def test_input_no_output_reads_is_still_checked(chain):
    """At 40 input samples per output and 1 integer delay bit, the input between two launch parts'
    outputs is read by none of them: a sample outside the format there still refuses the block."""
    from ifproc import InputError

    cfg = Config(
        topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1),
        rates=Rates(fs_in_hz=40 * 10**6, fs_out_hz=10**6, coeff_period_samples=1000),
        delay=DelayConfig(int_bits=1),
    )
    emu = Emulator(cfg, n_threads=2)
    n_in = 800_000
    n_out = emu.outputs_ready(n_in)
    chunk = emu._block_chunk(n_out)
    (_, count), _ = emu._split(n_out, chunk)  # the first part's outputs end at chunk * count
    x = np.zeros((1, n_in, 2), np.int16)
    x[0, 40 * (chunk * count - 1) + 20, 0] = 200  # past the last output's lookahead (+5), before the next's reach
    with pytest.raises(InputError, match=r"block offset"):
        emu.process(x)
    assert emu.next_input_sample == 0


def test_strided_input_blocks_give_the_same_bits(chain):
    """Blocks sliced out of a longer recording (rows not adjacent: read in place), every other sample
    and Fortran order (copied once): the same bits as contiguous blocks; a bad sample in a slice is
    named at its place."""
    from ifproc import InputError

    _, delays, coeffs, x = _scenario(chain, 15)
    big = np.zeros((x.shape[0], 3 * N_IN, 2), x.dtype)
    big[:, N_IN : 2 * N_IN] = x
    every_other = np.zeros((x.shape[0], 2 * N_IN, 2), x.dtype)
    every_other[:, ::2] = x
    results = []
    for blocks in (
        [x[:, :2500], x[:, 2500:]],
        [big[:, N_IN : N_IN + 2500], big[:, N_IN + 2500 : 2 * N_IN]],
        [every_other[:, :5000:2], every_other[:, 5000::2]],
        [np.asfortranarray(x[:, :2500]), np.asfortranarray(x[:, 2500:])],
    ):
        emu = Emulator(chain.cfg)
        chain.apply_loads(emu, delays, coeffs)
        results.append(np.concatenate([emu.process(b).beams.numpy() for b in blocks], axis=1))
    for r in results[1:]:
        assert np.array_equal(r, results[0])
    assert x.dtype == np.int16
    bad = big.copy()
    bad[2, N_IN + 1234, 1] = 300  # outside the 8-bit ADC
    with pytest.raises(InputError, match=r"stream 2 .*block offset 1234\): value \(-?\d+, 300\)"):
        Emulator(chain.cfg).process(bad[:, N_IN : N_IN + 2500])
