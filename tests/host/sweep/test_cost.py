"""host.sweep.cost: every rule on hand-worked cases, the default design as docs/cost.md states it, bad input."""

from __future__ import annotations

import json
import re
from fractions import Fraction
from pathlib import Path

import pytest

from host.sweep.cost import (
    INTEL_AGILEX,
    TARGETS,
    XILINX_DSP48E2,
    CostError,
    cost,
    get_target,
    memory_blocks,
    multiplier_blocks,
    operand_pieces,
)
from ifproc.datapath.config import Config, FirConfig, Topology
from ifproc.datapath.fixed import Format, Requant
from ifproc.errors import IfprocError

DOC = Path(__file__).resolve().parents[3] / "docs" / "cost.md"
CFG = Config()
HALF = Fraction(1, 2)


def test_target_names():
    assert sorted(TARGETS) == ["intel-agilex", "xilinx-dsp48e2"]
    assert get_target("xilinx-dsp48e2") is XILINX_DSP48E2 and get_target("intel-agilex") is INTEL_AGILEX


def test_signed_operand_pieces():
    # a signed operand splits into a signed top piece and unsigned low pieces: on the DSP48E2's
    # 18-bit port (17 unsigned) 18 bits are one piece, 19..35 two (17 + signed 18), 36 three
    assert [operand_pieces(n, 18, 17) for n in (2, 18, 19, 35, 36, 52, 53)] == [1, 1, 2, 2, 3, 3, 4]
    # the 27-bit port holds 26 unsigned bits: 53 = 26 + 27 is two pieces, 54 three
    assert [operand_pieces(n, 27, 26) for n in (27, 28, 53, 54)] == [1, 2, 2, 3]
    # a port that takes as many unsigned bits as signed (Intel 27x27): 54 = 27 + 27 is two
    assert [operand_pieces(n, 27, 27) for n in (27, 28, 54, 55)] == [1, 2, 2, 3]


@pytest.mark.parametrize(
    "a, b, blocks, pieces",
    [
        (18, 18, 1, (1, 1)),
        (27, 18, 1, (1, 1)),
        (18, 27, 1, (1, 1)),  # transposed: 27 on the 27-bit port
        (18, 8, 1, (1, 1)),  # the default FIR product
        (28, 18, 2, (2, 1)),  # 28 = signed 27 + unsigned 1 on port A
        (27, 19, 2, (1, 2)),  # 19 = signed 18 + unsigned 1 on port B (or 27 split on B: also 2)
        (26, 26, 2, (1, 2)),
        (30, 30, 4, (2, 2)),  # 2 pieces either way on both ports
        (35, 35, 4, (2, 2)),  # 35 = 27 + 8 on A, 35 = 18 + 17 on B
        (44, 35, 4, (2, 2)),
        (36, 36, 6, (2, 3)),  # one 36 must go on B: 3 pieces there (18 + 17 + 1), 2 on A
        (54, 18, 3, (3, 1)),  # 54 = 27 + 26 + 1 on A
    ],
)
def test_dsp48e2_tiling(a, b, blocks, pieces):
    t = multiplier_blocks(a, b, XILINX_DSP48E2)
    assert (t.blocks, t.mode, t.pieces) == (blocks, "27x18", pieces)


@pytest.mark.parametrize(
    "a, b, blocks, mode",
    [
        (18, 19, HALF, "18x19"),  # one of the block's two 18x19 multipliers
        (19, 18, HALF, "18x19"),  # transposed
        (18, 18, HALF, "18x19"),
        (18, 8, HALF, "18x19"),
        (19, 19, 1, "18x19"),  # two halves (19 on the 18-bit port is 18 + 1); 27x27 also 1: first listed
        (27, 27, 1, "27x27"),
        (19, 36, 1, "18x19"),  # Intel's table: 19x36 on one block (36 = 18 + 18 on the 18-bit port)
        (36, 36, 2, "18x19"),  # Intel's table: 2 blocks (four 18x19 pieces)
        (30, 30, 2, "18x19"),  # four halves; 27x27 would take 4
        (54, 54, 4, "27x27"),  # Intel's table: 4 blocks (27 + 27 both ways); halves would take 9
    ],
)
def test_intel_tiling(a, b, blocks, mode):
    t = multiplier_blocks(a, b, INTEL_AGILEX)
    assert (t.blocks, t.mode) == (blocks, mode)


def test_memory_aspects():
    # the default FIR table: 32 phases x 8 taps x 18 bits read a phase at a time, 32 x 144
    assert memory_blocks(32, 8 * 18, XILINX_DSP48E2.memory) == (4, (512, 36))  # 144 / 36 = 4
    assert memory_blocks(32, 8 * 18, INTEL_AGILEX.memory) == (4, (512, 40))  # ceil(144 / 40) = 4
    # a history bank: ceil(2057 / 8) = 258 samples of 2 x 8 bits
    assert memory_blocks(258, 16, XILINX_DSP48E2.memory) == (1, (1024, 18))
    assert memory_blocks(258, 16, INTEL_AGILEX.memory) == (1, (1024, 20))  # 2Kx10 would take 2
    assert memory_blocks(2048, 18, XILINX_DSP48E2.memory) == (2, (2048, 9))  # 2 x 2Kx9 (ties 2 x 1Kx18)
    assert memory_blocks(4096, 40, INTEL_AGILEX.memory).blocks == 8  # 2Kx10: 2 x 4; 512x40: 8 x 1
    assert memory_blocks(16384, 1, XILINX_DSP48E2.memory) == (1, (16384, 1))


def test_default_design_per_path():
    c = cost(CFG)
    assert [(p.stage, p.count, p.a_bits, p.b_bits, p.blocks) for p in c.products] == [
        ("fir", 16, 18, 8, 16),  # 8 taps x (I, Q), tap x ADC sample
        ("product", 4, 18, 18, 4),  # the reference RTL's 4 real products
    ]
    assert c.blocks_per_path == 20 and cost(CFG, "intel-agilex").blocks_per_path == 10
    # active tau0 27 + tau1 18 + a0, a1, b0, b1 4 x 18; pending delay word 64 + 27 + 18 and coefficient
    # word 64 + 4 x 18; state: delay accumulator 11 + 16 + 24 + 1, coefficient accumulators
    # 2 x (max(17 + 15, 17 + 17) + 2) (t < 103,000 has 17 bits)
    assert c.registers == (27 + 18 + 72, 109 + 136, 52 + 2 * 36) and c.registers.total == 486
    # per stream (4 paths, one copy each): 4 tables x 4 BRAM18 + 4 histories x 8 banks x 1 BRAM18
    assert c.paths_per_stream == 4 and c.memory_per_stream == 4 * 4 + 4 * 8 * 1 == 48
    assert (c.n_paths, c.topology.n_streams) == (42 * 2 * 16, 42 * 2 * 4)
    assert (c.blocks, c.memory) == (1344 * 20, 336 * 48)


def test_ata350_link_at_1khz():
    c = cost(CFG, n_antennas=350)  # 2 pols x 4 tunings x 4 beams per tuning: 16 beams per pol
    assert c.n_paths == 350 * 2 * 16 == 11200
    # a load: kind 1 + path index ceil(log2 11200) = 14 + its word; every path each 1 ms
    assert (c.link.delay_load_bits, c.link.coeff_load_bits) == (1 + 14 + 109, 1 + 14 + 136)
    assert c.link.delay_rate_hz == c.link.coeff_rate_hz == 1000
    assert c.link_bps == 11200 * 1000 * (124 + 151) == 3.08e9
    assert (c.blocks, c.memory) == (11200 * 20, 2800 * 48)
    # 32 beams of 350 paths: 2 x 349 adders of 18 + 9 bits each
    assert c.beam_adder_bits == 32 * 2 * 349 * 27


def test_sharing_time_multiplexes_a_stage():
    c = cost(CFG, share=True)
    assert c.mux_factor == 4  # floor(412 MHz / 103 MS/s)
    assert [p.blocks for p in c.products] == [16 // 4, 1] and c.blocks_per_path == 5
    assert cost(CFG, "intel-agilex", share=True).blocks_per_path == 4 * HALF + HALF
    assert c.memory_per_stream == 4 + 8  # one copy serves the stream's 4 paths
    assert cost(CFG, share=True, clock_hz=300e6).blocks_per_path == 8 + 2  # factor 2
    assert cost(CFG, clock_hz=300e6).mux_factor == 2 and cost(CFG, clock_hz=300e6).blocks_per_path == 20


def test_direct_form_and_karatsuba():
    c = cost(CFG, form="direct")
    # tau1 18 bits x (n - n_eff) < 103,000 (17 bits, 18 signed); a1, b1 18 bits x t (the same)
    assert [(p.stage, p.count, p.a_bits, p.b_bits, p.blocks) for p in c.products[1:3]] == [
        ("delay", 1, 18, 18, 1),
        ("coeff", 2, 18, 18, 2),
    ]
    assert c.blocks_per_path == 23 and c.registers.state == 17  # the n - n_eff counter
    # a delay load once a second: n - n_eff < 103,000,000 has 27 bits, 28 signed: 2 x 1 of 27x18
    slow = cost(CFG, form="direct", delay_period_samples=103_000_000)
    assert slow.products[1].b_bits == 28 and slow.products[1].blocks == 2 and slow.link.delay_rate_hz == 1
    k = cost(CFG, karatsuba=True)
    assert [(p.count, p.a_bits, p.b_bits) for p in k.products[1:]] == [(1, 18, 19), (2, 18, 19)]
    assert k.blocks_per_path == 16 + 3 and cost(CFG, "intel-agilex", karatsuba=True).blocks_per_path == 8 + 3 * HALF
    # a 27-bit FIR output: 27x18 products fit one DSP48E2, but the sums y_I + y_Q (28) and b - a
    # (19) each cross a port: Karatsuba then costs 2 + 2 x 2 against 4
    wide = CFG.replace(fir=FirConfig(out=Requant(Format(True, 27, 16))))
    assert cost(wide).blocks_per_path - 16 == 4 and cost(wide, karatsuba=True).blocks_per_path - 16 == 6


def test_subsets_per_stream_and_beam():
    topo = Topology(n_antennas=4, pols=("X",), n_tunings=1, beams_per_tuning=2, subsets=((0, 1, 2, 3), (0, 1)))
    c = cost(Config(topology=topo))
    assert c.n_paths == 6 and c.paths_per_stream == 2  # antennas 0 and 1 feed both beams
    table = c.memories[0]
    assert (table.copies_per_stream, table.copies) == (2, 2 + 2 + 1 + 1)
    assert c.memory == 6 * (4 + 8) and c.memory_per_stream == 2 * (4 + 8)
    assert c.beam_adder_bits == 2 * 3 * (18 + 2) + 2 * 1 * (18 + 1)
    assert c.link.coeff_load_bits == 1 + 3 + 136  # 6 paths: a 3-bit index
    assert cost(Config(topology=topo), share=True).memory == 4 * (4 + 8)
    assert cost(Config(topology=topo), n_antennas=4).n_paths == 8  # counts given: every beam on every antenna


def test_counts_override_the_topology():
    c = cost(CFG, n_antennas=8, n_pols=1, n_tunings=2, n_beams=6)
    assert (c.topology.n_antennas, c.topology.pols, c.topology.n_tunings, c.topology.beams_per_tuning) == (
        8,
        ("X",),
        2,
        3,
    )
    assert c.n_paths == 8 * 6 and c.topology.n_streams == 8 * 2 and c.paths_per_stream == 3


def test_to_dict_is_json_and_matches():
    c = cost(CFG, n_antennas=350)
    d = json.loads(json.dumps(c.to_dict()))
    assert d["array"] == {
        "multiplier_blocks": c.blocks,
        "memory_blocks": c.memory,
        "register_bits": c.register_bits,
        "beam_adder_bits": c.beam_adder_bits,
        "link_bps": c.link_bps,
    }
    assert d["per_path"]["multiplier_blocks"] == 20 and d["per_stream"]["memory_blocks"] == 48
    assert d["per_path"]["register_bits"]["total"] == 486 and d["topology"]["n_paths"] == 11200


def _doc_blocks() -> list[str]:
    """The indented code blocks of docs/cost.md, each as its text without the indent."""
    text = DOC.read_text()
    return ["\n".join(line[4:] for line in m.group(0).splitlines()) for m in re.finditer(r"(?m)(^    .*\n)+", text)]


@pytest.mark.parametrize("target", ["xilinx-dsp48e2", "intel-agilex"])
@pytest.mark.parametrize("counts", [{}, {"n_antennas": 350}], ids=["ata42", "ata350"])
def test_docs_state_what_the_code_prints(target, counts):
    printed = "\n".join(cost(CFG, target, **counts).lines())
    assert any(printed in block for block in _doc_blocks()), f"docs/cost.md lacks:\n{printed}"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"target": "virtex"}, "target: 'virtex' is not a known target (one of intel-agilex, xilinx-dsp48e2)"),
        ({"target": 42}, "target: 42 is not a Target or a target name (one of intel-agilex, xilinx-dsp48e2)"),
        ({"n_antennas": 0}, "n_antennas: 0 must be an integer >= 1"),
        ({"n_antennas": -3}, "n_antennas: -3 must be an integer >= 1"),
        ({"n_antennas": 2.5}, "n_antennas: 2.5 must be an integer >= 1"),
        ({"n_antennas": True}, "n_antennas: True must be an integer >= 1"),
        ({"n_antennas": 5000}, "n_antennas: 5000 must be an integer in [1, 4096]"),
        ({"n_pols": 0}, "n_pols: 0 must be an integer >= 1"),
        ({"n_pols": 3}, "n_pols: 3 must be an integer in [1, 2]"),
        ({"n_tunings": 0}, "n_tunings: 0 must be an integer >= 1"),
        ({"n_tunings": 17, "n_beams": 17}, "n_tunings: 17 must be an integer in [1, 16]"),
        ({"n_beams": 0}, "n_beams: 0 must be an integer >= 1"),
        ({"n_beams": 15}, "n_beams: 15 beams per pol must be a multiple of n_tunings = 4"),
        ({"n_beams": 260}, "n_beams / n_tunings: 65 must be an integer in [1, 64]"),
        ({"clock_hz": 100e6}, "clock_hz: 100000000.0 must be a finite number >= 1.55e+08"),
        ({"clock_hz": float("nan")}, "clock_hz: nan must be a finite number >= 1.55e+08"),
        ({"form": "fast"}, "form: 'fast' is not a form (one of accumulator, direct)"),
        ({"share": "yes"}, "share: 'yes' must be true or false"),
        ({"karatsuba": 1}, "karatsuba: 1 must be true or false"),
        ({"delay_period_samples": 0}, "delay_period_samples: 0 must be an integer >= 1"),
    ],
)
def test_bad_input_is_one_line_naming_the_argument(kwargs, message):
    with pytest.raises(CostError) as e:
        cost(CFG, **kwargs)
    assert str(e.value) == message and isinstance(e.value, IfprocError)
