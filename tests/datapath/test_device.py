"""The same kernels on a CUDA device give the same bits as on the CPU (skipped without a GPU)."""

from __future__ import annotations

import random

import numpy as np
import pytest
import warp as wp

from ifproc import Emulator, Format, Overflow, Quantization, Requant
from ifproc.datapath.fir import swar_ok

CUDA = [d for d in wp.get_devices() if d.is_cuda]

NAMES = ["default", "wrap", "wide"]


@pytest.fixture(scope="module")
def configs(chain):
    """On chain.cfg: the default shortcuts (packed FIR, SIMD lanes), the general stage 2 (WRAP), the
    general FIR (wide words)."""
    return {
        "default": chain.cfg,
        "wrap": chain.cfg.replace(beam=Requant(Format(True, 12, 4), Quantization.RND, Overflow.WRAP)),
        "wide": chain.cfg.replace(adc=Format(True, 16, 15)),
    }


@pytest.mark.skipif(not CUDA, reason="no CUDA device on this machine")
@pytest.mark.parametrize("name", NAMES)
def test_cuda_equals_cpu(chain, configs, name):
    cfg = configs[name]
    rng = random.Random(9)
    x = chain.random_samples(cfg, 20_000, rng)
    results = []
    for device in ("cpu", str(CUDA[0])):
        emu = Emulator(cfg, device=device)
        delays, coeffs = chain.random_loads(cfg, 0, emu.outputs_ready(20_000), random.Random(4))
        chain.apply_loads(emu, delays, coeffs)
        results.append((emu.fast_paths, chain.run_blocks(emu, x, [7_777])))
    # the same shortcuts, but the native SIMD lanes (FIR sums, pass 3), which only the CPU has
    assert {**results[0][0], "fir_lanes": False, "product_lanes": False} == results[1][0]
    cpu, gpu = results[0][1], results[1][1]
    for k in ("beams", "resampler", "fir", "coeff", "product"):
        assert np.array_equal(cpu[k], gpu[k]), k
    for k in cpu["saturation"]:
        assert np.array_equal(cpu["saturation"][k], gpu["saturation"][k]), k


def test_device_configs_cover_the_kernel_variants(configs):
    """Runs everywhere: the three configurations above take different code paths."""
    assert list(configs) == NAMES  # the CUDA test runs on each of them
    paths = {name: Emulator(cfg).fast_paths for name, cfg in configs.items()}
    lanes_on = {"swar": True, "fir_lanes": True, "lanes": True, "product_lanes": True, "share_fir": True}
    assert paths["default"] == lanes_on
    assert paths["wrap"] == {**lanes_on, "lanes": False, "product_lanes": False}
    assert paths["wide"]["swar"] is False and not swar_ok(configs["wide"])
