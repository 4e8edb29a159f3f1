"""Golden files: the regression fixtures, the reader as emulator input, the block layout."""

from __future__ import annotations

import array
import json
import random
import struct
import sys

import numpy as np
import pytest

from host.scenario import load_scenario
from host.vectors.golden import rerun, run_golden
from ifproc import Emulator, IfprocError
from ifproc.formats.reader import GoldenFile
from ifproc.formats.schema import BLOCK_HEADER, Identity, decode_block, encode_block, time_ns
from ifproc.formats.verify import verify


def test_fixtures_exist_and_are_small(golden_files):
    assert {p.name for p in golden_files} >= {"ci.mcap", "ci_modes.mcap"}
    assert sum(p.stat().st_size for p in golden_files) < 4e6


# corners is recorded with the reference model in lockstep (its coverage): ~4 s to regenerate.
REGENERATED = ("ci", "ci_modes", pytest.param("corners", marks=pytest.mark.slow))


def test_every_fixture_is_regenerated(golden_files):
    assert sorted(p.stem for p in golden_files) == sorted(getattr(r, "values", (r,))[0] for r in REGENERATED)


@pytest.mark.parametrize("stem", REGENERATED)
def test_fixture_regenerates_bit_identical(fixtures_dir, stem, tmp_path):
    """Any change of arithmetic semantics (or of the scenario's traffic) fails here, naming the
    first differing sample: regenerate the fixtures only when the change is intended."""
    golden_file = fixtures_dir / "golden" / f"{stem}.mcap"
    old = GoldenFile(str(golden_file))
    new_path = str(tmp_path / "new.mcap")
    rerun(old, new_path)
    new = GoldenFile(new_path)
    assert new.config == old.config
    assert new.fir_table == old.fir_table
    for kind in ("delay", "coeff"):
        assert list(new.register_loads(kind)) == list(old.register_loads(kind)), kind
    # ci_modes predates the resampler tap (regenerated with its recorded stages): a file without it
    taps = ("fir", "coeff", "product") if stem == "ci_modes" else ("resampler", "fir", "coeff", "product")
    assert new.stages == old.stages == ("adc", *taps, "beam")
    assert (new.start_sample, new.coverage) == (old.start_sample, old.coverage)
    for stage in old.stages:
        rep = verify(str(golden_file), new_path, stage, max_report=3)
        assert rep.ok, "\n".join(m.describe() for m in rep.first)
        assert rep.compared == sum(c.samples for c in old.channels.values() if c.kind == stage and c.ident)


@pytest.mark.parametrize("stem", ["ci", "corners"])  # corners: reset at output sample 677, two tunings, subsets
def test_reader_feeds_the_emulator_and_reproduces_every_stage(fixtures_dir, stem):
    g = GoldenFile(str(fixtures_dir / "golden" / f"{stem}.mcap"))
    emu = Emulator(g.config, g.start_sample)
    g.load_registers(emu)
    got = {s: [] for s in ("fir", "coeff", "product", "beam")}
    for m, x in g.input_blocks():
        assert m == emu.next_input_sample
        r = emu.process(x, taps=True)
        for s in ("fir", "coeff", "product"):
            got[s].append(r.taps[s].numpy())
        got["beam"].append(r.beams.numpy())
    for stage, parts in got.items():
        arr = np.concatenate(parts, axis=1)
        for ident in g.select(stage):
            want = np.concatenate([np.asarray(b.values).reshape(-1, 2) for b in g.blocks(ident)])
            np.testing.assert_array_equal(arr[ident.index], want, err_msg=ident.topic)


def test_fixture_exercises_the_register_traffic(golden_files):
    g = GoldenFile(str(golden_files[0]))
    cfg = g.config
    delays = [d for d in g.register_loads("delay") if d["path"] == 0]
    assert len(delays) == 2 and delays[1]["tau1"] == -delays[0]["tau1"] != 0
    one, shift = 1 << cfg.delay.frac_bits, cfg.delay.rate_shift
    d0, d1 = delays
    tau_before_step = d0["tau0"] + (d0["tau1"] * d1["n"] >> shift)
    assert d0["tau0"] // one < tau_before_step // one  # the rate crossed an integer sample
    assert d1["tau0"] // one < tau_before_step // one  # the step goes back across one
    coeffs = [c for c in g.register_loads("coeff") if c["path"] == 0]
    period = cfg.rates.coeff_period_samples
    assert [c["n"] for c in coeffs] == list(range(0, period * len(coeffs), period)) and len(coeffs) >= 5
    assert any(c["a1"] or c["b1"] for c in coeffs)


def test_saturation_is_exercised_by_the_modes_fixture(golden_files):
    g = GoldenFile(str(next(p for p in golden_files if p.stem == "ci_modes")))
    sat = json.loads(g.metadata["ifproc-golden-end"]["saturation"])
    assert sum(sat["fir"]) > 0 and sum(sat["beam"]) > 0
    assert g.config.beam.overflow.name == "WRAP"


def test_version_1_block_layout_is_read_as_documented():
    """Files of format version 1 (encoding ifproc-block) stay readable: the header as documented."""
    ident = Identity("fir", 5, 3, 1, "Y", 0, 1)
    head = struct.pack("<4sBBBBBBHHBBB3xIQ", b"IFPB", 1, 1, 1, 18, 16, 4, 5, 3, 1, 0, 1, 2, 2**40 + 7)
    data = head + struct.pack("<4i", 1, -1, 131071, -131072)
    assert BLOCK_HEADER.size == 32 == len(head)
    blk = decode_block(data, ident, "test")
    assert list(blk.values) == [1, -1, 131071, -131072] and blk.format == "s18.16"
    assert (blk.first_sample, blk.n_samples) == (2**40 + 7, 2)
    beam = Identity("beam", 0, None, 0, "X", 0, 0)
    small = (
        struct.pack("<4sBBBBBBHHBBB3xIQ", b"IFPB", 1, 4, 1, 16, 8, 2, 0, 0xFFFF, 0, 0, 0, 1, 0) + b"\xfe\xff\x03\x00"
    )
    assert list(decode_block(small, beam, "test").values) == [-2, 3]
    with pytest.raises(IfprocError, match="does not match its channel"):
        decode_block(data, Identity("fir", 4, 3, 1, "Y", 0, 1), "f.mcap: /fir message 1")


def test_sample_block_round_trips_every_input_width():
    ident = Identity("fir", 5, 3, 1, "Y", 0, 1)
    vals = [1, -1, 131071, -131072, 0, 7]
    for code, width in (("b", 1), ("h", 2), ("i", 4), ("q", 8)):
        small = [max(-128, min(127, v)) for v in vals] if width == 1 else vals if width > 2 else [v // 8 for v in vals]
        data = encode_block(ident, True, 18, 16, 2**40 + 7, 3, array.array(code, small).tobytes(), width)
        blk = decode_block(data, ident, "test")
        assert list(blk.values) == small and blk.format == "s18.16" and blk.first_sample == 2**40 + 7
    with pytest.raises(IfprocError, match="does not match its channel"):
        decode_block(data, Identity("fir", 4, 3, 1, "Y", 0, 1), "f.mcap: /fir message 1")
    with pytest.raises(IfprocError, match=r"f.mcap: /fir message 1: not an ifproc.SampleBlock message"):
        decode_block(data[:-3], ident, "f.mcap: /fir message 1")


def test_log_time_is_floor_of_emulated_ns(golden_files):
    assert time_ns(103, 103_000_000) == 1000
    assert time_ns(1, 103_000_000) == 9  # 9.708... ns, floored
    g = GoldenFile(str(golden_files[0]))
    ident = g.select("beam", "X/0/0")[0]
    last = list(g.blocks(ident))[-1]
    info = g.channels[ident.topic]
    assert info.first_time_ns == 0 and info.last_time_ns == time_ns(last.first_sample, 103_000_000) > 0


def test_other_format_version_is_refused(tmp_path, monkeypatch):
    import ifproc.formats.recorder

    monkeypatch.setattr(ifproc.formats.recorder, "FORMAT_VERSION", 3)
    path = str(tmp_path / "v3.mcap")
    run_golden(path, load_scenario("ci").with_duration_ms(0.005))
    with pytest.raises(
        IfprocError, match=r"v3.mcap: ifproc-golden format version '3'; this ifproc reads versions 1 and 2"
    ):
        GoldenFile(path)


def test_not_a_golden_file(tmp_path):
    p = tmp_path / "x.mcap"
    p.write_bytes(b"hello")
    with pytest.raises(IfprocError, match=r"x\.mcap: not an MCAP file"):
        GoldenFile(str(p))
    with pytest.raises(IfprocError, match="cannot read"):
        GoldenFile(str(tmp_path / "missing.mcap"))


@pytest.mark.parametrize("wide, width", [(4, 2), (4, 1), (2, 1), (4, 3)])
def test_narrow_is_array_conversion_and_refuses_what_does_not_fit(wide, width):
    from ifproc.formats.schema import narrow

    codes = {1: "b", 2: "h", 4: "i"}
    lo, hi = -(1 << (8 * width - 1)), (1 << (8 * width - 1)) - 1
    rng = random.Random(wide * 10 + width)
    vals = [lo, hi, -1, 0, 1, *(rng.randint(lo, hi) for _ in range(1000))]
    raw = array.array(codes[wide], vals).tobytes()
    got = narrow(raw, wide, width, "t")
    if width in codes:
        assert got == array.array(codes[width], vals).tobytes()
    else:  # 3 bytes: no array type; compare with int.to_bytes
        assert got == b"".join(v.to_bytes(width, sys.byteorder, signed=True) for v in vals)
    for bad in (hi + 1, lo - 1):
        with pytest.raises(ValueError, match="does not fit in"):
            narrow(array.array(codes[wide], [*vals, bad]).tobytes(), wide, width, "t")


def test_int8_samples_of_a_wider_adc_are_recorded_widened(tmp_path):
    """int8 input to a 12-bit ADC's recording: widened to the 2-byte container, values kept."""
    from ifproc import Config, Format, Topology
    from ifproc.formats.recorder import Recorder

    cfg = Config(
        topology=Topology(n_antennas=1, pols=("X",), n_tunings=1, beams_per_tuning=1), adc=Format(True, 12, 11)
    )
    x = np.random.default_rng(2).integers(-128, 128, size=(cfg.topology.n_streams, 100, 2)).astype(np.int8)
    path = str(tmp_path / "g.mcap")
    rec = Recorder(path, cfg, stages=("adc", "beam"))
    rec.input_block(0, x)
    rec.output_block(Emulator(cfg).process(x))
    rec.finish()
    g = GoldenFile(path)
    (ident,) = g.select("adc")
    got = [v for blk in g.blocks(ident) for v in blk.values]
    assert got == x[0].ravel().tolist()
