"""host.sweep.metrics: the applied coefficients are the datapath's, bit for bit; the input cache is the simulation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from host import sweep as sw
from host.leo.run import emulate, prepare
from host.sweep import metrics
from host.sweep.store import Store
from ifproc.datapath.config import Config
from ifproc.datapath.fixed import Format, Overflow, Quantization, Requant, requantize

TINY = {"window_ms": 0.4, "settle_ms": 0.1, "coeff_period_samples": 10300}


@pytest.mark.parametrize(("quant", "ovf"), list(itertools.product(Quantization, Overflow)))
def test_requantize_array_is_the_reference(quant, ovf):
    rng = np.random.default_rng(int(quant) * 10 + int(ovf))
    v = np.concatenate([rng.integers(-(1 << 40), 1 << 40, 4000), np.arange(-70, 70) << 13])  # ties and odd q
    for frac_in, fmt in ((16, Format(True, 12, 6)), (6, Format(True, 12, 8)), (20, Format(False, 10, 4))):
        rq = Requant(fmt, quant, ovf)
        if ovf == Overflow.SAT_SYM and not fmt.signed:
            continue
        got = metrics.requantize_array(v, frac_in, rq)
        want = np.array([requantize(int(x), frac_in, rq)[0] for x in v])
        assert np.array_equal(got, want)


@pytest.fixture(scope="module")
def tiny_plan():
    return sw.build_plan({"coeff.reg_bits": [12]}, scenario=TINY)


def test_applied_coefficients_equal_the_emulator_taps(tiny_plan):
    plan = tiny_plan
    pt = plan.points[0]
    prep = prepare(plan.scenario_for(pt.period_samples, plan.realizations[0]), Config.from_dict(pt.config),
                   antennas=plan.antennas)  # fmt: skip
    taps = {}

    def keep(blk):
        c = blk.taps["coeff"].numpy()
        for j in range(blk.n_samples):
            taps[blk.first_sample + j] = c[:, j]

    emulate(prep, taps=True, on_block=keep, n_threads=1)
    n_s = metrics.sample_grid(prep.n_total)
    topo = prep.config.topology
    for b in (0, 1):
        got = metrics.applied_coefficients(prep, n_s, b)  # (T, antennas, 2)
        for p, (a, _pol, _t, bb) in enumerate(topo.paths):
            if bb == b:
                want = np.array([taps[n][p] for n in n_s.tolist()])
                assert np.array_equal(got[:, a], want), (b, p)


def test_cache_keys_follow_the_null_design_and_the_fit():
    """The ideal weights (float model, ideal coefficients) change with the null design and nothing else a
    point sets; the wide-width reference changes with the fit too.  No point reuses another's."""
    plan = sw.build_plan({"null.depth_db": [40, 60], "host.fit": ["endpoint", "minimax"]}, scenario=TINY)
    r = plan.realizations[0]
    by = {(p.params["null.depth_db"], p.params["host.fit"]): p for p in plan.points}
    ideal = {k: metrics.ideal_key(plan, r, p.null_design) for k, p in by.items()}
    assert ideal[40.0, "endpoint"] == ideal[40.0, "minimax"] != ideal[60.0, "endpoint"] == ideal[60.0, "minimax"]
    assert ideal[60.0, "endpoint"] == metrics.ideal_key(plan, r)  # 60 dB: the scenario's own design
    assert len({metrics.reference_key(plan, p, r) for p in plan.points}) == 4
    for method in ("svd", "iterated"):
        other = sw.build_plan({"null.method": [method], "null.points": [5]}, scenario=TINY)
        assert metrics.ideal_key(other, r, other.points[0].null_design) not in ideal.values()


def test_cached_input_is_the_simulation(tiny_plan, tmp_path, monkeypatch):
    import host.leo.simulate

    plan = tiny_plan
    r, pt = plan.realizations[0], plan.points[0]
    calls = []
    real = host.leo.simulate.simulate
    monkeypatch.setattr(host.leo.simulate, "simulate", lambda *a, **k: calls.append(1) or real(*a, **k))
    key = metrics.make_input(plan, r, pt.config, str(tmp_path))
    assert metrics.make_input(plan, r, pt.config, str(tmp_path)) == key and len(calls) == 1  # once
    inp = Store(tmp_path).open_input(key)
    fresh = prepare(plan.scenario_for(pt.period_samples, r), Config.from_dict(pt.config), antennas=plan.antennas)
    assert np.array_equal(inp.samples, fresh.stimulus.samples) and inp.clips == fresh.stimulus.clips
    assert not inp.samples.blocks.flags.writeable and inp.samples.shape == fresh.stimulus.samples.shape
    inp.release()  # pages dropped, the map still reads the same bits
    b = inp.samples.block
    for lo, hi in ((0, 100), (b, 2 * b), (b - 5, b + 7), (0, inp.samples.shape[1])):  # one block, or across two
        assert np.array_equal(inp.samples[:, lo:hi], fresh.stimulus.samples[:, lo:hi]), (lo, hi)


def test_interrupted_cache_entry_is_not_complete(tmp_path):
    store = Store(tmp_path)

    def boom():
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        store.get_or_make("adc", "k", boom)
    assert not store.has("adc", "k") and not any(p.suffix in (".npy", ".json") for p in (tmp_path / "inputs").iterdir())
    # an .npy without its .json (killed between the two renames) is not complete either: it is redone
    store.get_or_make("adc", "k", lambda: (np.zeros((1, 1, 4, 2), np.int8), {"clips": 0, "n_in": 4}))
    (tmp_path / "inputs" / "adc-k.json").unlink()
    assert not store.has("adc", "k")
    with pytest.raises(sw.SweepError, match="cached input unreadable"):
        store.open_input("k")
    store.get_or_make("adc", "k", lambda: (np.ones((1, 1, 4, 2), np.int8), {"clips": 3, "n_in": 3}))
    inp = store.open_input("k")
    assert inp.clips == 3 and inp.samples.shape == (1, 3, 2) and np.asarray(inp.samples).sum() == 6
