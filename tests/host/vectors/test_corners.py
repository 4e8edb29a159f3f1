"""The corners scenario: what its traffic reaches, measured, and that it separates every mode.

The fixture fixtures/golden/corners.mcap is the built-in `corners` recorded with every tap; its
coverage was counted by the reference model's observer while it was recorded.
"""

from __future__ import annotations

import array
import dataclasses
import itertools

import pytest

from host.blocks import Tee
from host.scenario import load_scenario, replace
from host.vectors.coverage import POINT_KINDS, Coverage, measure, missing
from host.vectors.golden import run_golden
from ifproc import ReferenceEmulator
from ifproc.cli import main
from ifproc.datapath.config import STAGES, Config
from ifproc.datapath.fixed import Format, Overflow, Quantization, Requant, requantize
from ifproc.formats.diagnose import classify
from ifproc.formats.reader import GoldenFile
from ifproc.formats.recorder import Recorder
from ifproc.formats.schema import Samples
from ifproc.formats.verify import verify


@pytest.fixture(scope="module")
def corners(fixtures_dir) -> GoldenFile:
    return GoldenFile(str(fixtures_dir / "golden" / "corners.mcap"))


@pytest.fixture(scope="module")
def golden_rows(corners) -> dict:
    """Every recorded sample, {stage: {row: [(I, Q), ...]}}, for comparisons without a file."""
    return {
        s: {i.index: [(v[1], v[2]) for v in corners.samples(i)] for i in corners.select(s)}
        for s in (*STAGES[:3], "beam")
    }


class Values:
    """An observer that keeps the exact values in front of each requantization point."""

    def __init__(self):
        self.values = {s: set() for s in STAGES}

    def requant(self, point, row, n, v, code):
        self.values[point].add(v)

    def position(self, path, n, tau, m, phase):
        pass


@pytest.fixture(scope="module")
def observed(corners) -> dict[str, set[int]]:
    obs = Values()
    ref = ReferenceEmulator(corners.config, corners.start_sample, observer=obs)
    corners.load_registers(ref)
    for _, x in corners.input_blocks():
        ref.process(x)
    return obs.values


def test_the_file_reaches_every_corner_and_stores_it(corners):
    cov = corners.coverage
    assert missing(cov) == []
    for point in STAGES:
        counts = cov["points"][point]
        assert counts["rounding_bits"] > 0 and counts["values"] > 10_000
        assert min(counts[k] for k in POINT_KINDS if k != "min_code") >= 100, (point, counts)
    # a delay load on every path at the reset, no coefficient load (677 is off an epoch boundary)
    want = {"tunings": 2, "beam_subsets": 3, "start_sample": 677, "reset_delay_loads": 16, "reset_coeff_loads": 0}
    assert cov["topology"] == want
    assert cov["outputs"] == {"first": 677, "end": 677 + 2057, "paths": 16, "beams": 8}
    assert cov["coeff"]["epochs_distinct"] == cov["coeff"]["epochs"] == 16
    assert corners.start_sample == 677 and corners.config.topology.n_tunings == 2


def test_info_prints_the_coverage(fixtures_dir, capsys):
    assert main(["info", str(fixtures_dir / "golden" / "corners.mcap")]) == 0
    out = capsys.readouterr().out
    assert "coverage (measured by the reference model" in out and "every corner is reached" in out
    assert "start_sample 677" in out
    fir = next(ln for ln in out.splitlines() if ln.split()[:1] == ["fir"])
    assert len(fir.split()) == 2 + len(POINT_KINDS) + 1  # name, rounding bits, values, the kinds


def test_a_file_without_coverage_says_so(ci_mcap, capsys):
    assert main(["info", ci_mcap]) == 0
    assert "coverage: not measured" in capsys.readouterr().out


@pytest.mark.parametrize(
    "kind",
    ["quantization", "overflow"],
)
def test_every_pair_of_modes_is_separated_at_every_point(corners, observed, kind):
    """The values in front of a point do not depend on that point's own modes, and its output is
    recorded (a tap, or the beam): a pair of modes is told apart by the file when some value
    requantizes differently under the two."""
    modes = Quantization if kind == "quantization" else Overflow
    for point, pt in zip(STAGES, corners.config.requant_points):
        vals = sorted(observed[point])
        for a, b in itertools.combinations(modes, 2):
            ra, rb = (dataclasses.replace(pt.requant, **{kind: m}) for m in (a, b))
            assert any(requantize(v, pt.frac_in, ra) != requantize(v, pt.frac_in, rb) for v in vals), (point, a, b)


def _with_mode(cfg: Config, point: str, **mode) -> Config:
    section = getattr(cfg, point)
    if point in ("fir", "coeff"):
        return cfg.replace(**{point: dataclasses.replace(section, out=dataclasses.replace(section.out, **mode))})
    return cfg.replace(**{point: dataclasses.replace(section, **mode)})


def _first_difference(corners, golden_rows, cfg: Config):
    """Replay the file through the reference model built from `cfg`, 62 input samples at a time,
    and return (stage, row, sample) of the first output that differs from the file, or None."""
    ref = ReferenceEmulator(cfg, corners.start_sample)
    corners.load_registers(ref)
    for _, x in corners.input_blocks():
        rows = x.tolist()
        for k in range(0, len(rows[0]), 62):
            r = ref.process([row[k : k + 62] for row in rows], taps=True)
            i0 = r.first_sample - corners.start_sample
            for stage in (*STAGES[:3], "beam"):
                got = r.beams if stage == "beam" else r.taps[stage]
                for row, samples in enumerate(got):
                    want = golden_rows[stage][row][i0 : i0 + r.n_samples]
                    if list(samples) != want:
                        j = next(j for j, (a, b) in enumerate(zip(samples, want)) if a != b)
                        return stage, row, r.first_sample + j
    return None


CASES = [
    (point, kind, mode)
    for point in STAGES
    for kind, modes in (("quantization", Quantization), ("overflow", Overflow))
    for mode in modes
    if mode.name not in ("RND_CONV", "SAT")  # the file's modes at every point
]


@pytest.mark.parametrize("point, kind, mode", CASES, ids=[f"{p}-{m.name}" for p, _, m in CASES])
def test_the_model_with_one_mode_changed_differs_from_the_file(corners, golden_rows, point, kind, mode):
    cfg = corners.config
    assert getattr(getattr(cfg.requant_points, point).requant, kind).name in ("RND_CONV", "SAT")
    first = _first_difference(corners, golden_rows, _with_mode(cfg, point, **{kind: mode}))
    assert first is not None, f"{point} {kind} {mode.name} reproduces corners.mcap"
    assert first[0] == point  # it shows first where the mode acts


def test_the_issue_bug_coeff_rnd_fails_verify_naming_stage_path_and_sample(corners, tmp_path, capsys):
    """RTL with RND instead of RND_CONV in the coefficient stage passed all of `ci`.  The model
    with that bug, recorded for its first three blocks, fails verify against corners.mcap."""
    cfg = _with_mode(corners.config, "coeff", quantization=Quantization.RND)
    path = str(tmp_path / "rnd.mcap")
    ref = ReferenceEmulator(cfg, corners.start_sample)
    with Recorder(path, cfg, stages=("adc", "fir", "coeff", "product", "beam"), start_sample=677) as rec:
        corners.load_registers(ref)
        for (m, x), _ in zip(corners.input_blocks(), range(3)):
            rec.input_block(m, x)
            rec.output_block(_as_arrays(ref.process(x, taps=True)))
    argv = ["verify", str(corners.path), path, "--max-report", "1"]
    assert main(argv) == 2  # a part of the golden range: refused ...
    assert main([*argv, "--allow-partial"]) == 1  # ... compared with --allow-partial
    out = capsys.readouterr().out
    assert "MISMATCH stage coeff, path (antenna 0, pol X, tuning 0, beam 0), sample 897 (" in out
    assert "64 of 615 differ, first at sample 897 PARTIAL [677, 1292) of [677, 2734)" in out
    rep = verify(str(corners.path), path, "fir", allow_partial=True)
    assert rep.ok and rep.partial  # upstream of the change: identical


def _as_arrays(r):
    """A reference BlockResult with its nested lists as the int32 buffers the recorder takes."""

    def flat(rows):
        out = Samples(len(rows), r.n_samples)
        out.data = array.array("i", [c for row in rows for iq in row for c in iq])
        return out

    return dataclasses.replace(r, beams=flat(r.beams), taps={k: flat(v) for k, v in r.taps.items()})


def test_classify_names_the_corners():
    rq = Requant(Format(True, 8, 2), Quantization.RND_CONV, Overflow.SAT)  # frac_in 4: s = 2, h = 2
    assert classify(0b0110, 4, rq) == ("tie_odd_pos", None)  # q = 1
    assert classify(0b1010, 4, rq) == ("tie_even_pos", None)  # q = 2
    assert classify(-2, 4, rq) == ("tie_odd_neg", None)  # q = -1
    assert classify(-6, 4, rq) == ("tie_even_neg", None)  # q = -2
    assert classify(3, 4, rq) == ("up_pos", None) and classify(-5, 4, rq) == ("up_neg", None)  # r = 3 > h
    assert classify(1, 4, rq) == ("down_pos", None) and classify(-3, 4, rq) == ("down_neg", None)  # r = 1
    assert classify(4 * 127 + 2, 4, rq) == (None, "sat_high")  # q = 127: q + 1 is out of range
    assert classify(4 * -128, 4, rq) == (None, "min_code")
    assert classify(4 * -129, 4, rq) == (None, "sat_low")
    assert classify(4 * -128 + 2, 4, dataclasses.replace(rq, overflow=Overflow.SAT_SYM)) == (None, "min_code")


def test_coverage_counts_what_classify_says(corners):
    """The observer's inline counting equals :func:`classify` on every value (a sample of the run)."""
    cfg = corners.config
    cov = Coverage(cfg)
    want = {s: dict.fromkeys(("values", *POINT_KINDS), 0) for s in STAGES}

    class Both(Values):
        def requant(self, point, row, n, v, code):
            cov.requant(point, row, n, v, code)
            pt = getattr(cfg.requant_points, point)
            want[point]["values"] += 1
            for k in classify(v, pt.frac_in, pt.requant):
                if k:
                    want[point][k] += 1

        def position(self, *a):
            cov.position(*a)

    ref = ReferenceEmulator(cfg, corners.start_sample, observer=Both())
    corners.load_registers(Tee(ref, cov))
    _, x = next(corners.input_blocks())
    ref.process(x)
    assert cov.points == want


def test_corner_traffic_for_another_configuration(tmp_path):
    """`traffic = "corners"` on the narrow widths and other modes of ci_modes, one pol, one tuning:
    every corner it can reach is reached (a single tuning and no subsets are reported missing)."""
    sc = replace(load_scenario("ci"), name="ci-corners", traffic="corners", pols=("X",), duration_ms=0.01)
    sc = dataclasses.replace(
        sc,
        coeff_period_samples=100,
        start_sample=5,
        config={
            "fir": {"out": {"bits": 10, "frac": 9, "quantization": "RND_INF", "overflow": "SAT_ZERO"}},
            "coeff": {"out": {"bits": 12, "frac": 10, "quantization": "TRN_ZERO", "overflow": "WRAP"}},
            "product": {"bits": 9, "frac": 8, "quantization": "RND_ZERO", "overflow": "SAT_SYM"},
            "beam": {"bits": 6, "frac": 5, "quantization": "TRN", "overflow": "WRAP"},
        },
    )
    run = run_golden(str(tmp_path / "c.mcap"), sc, taps=("coeff",))
    g = GoldenFile(run.path)
    assert g.coverage == measure(g)  # replaying the file counts the same
    assert missing(g.coverage) == ["topology tunings 1", "topology beam_subsets 0"]
