"""The same kernels on a CUDA device give the same bits as on the CPU (skipped without a GPU)."""
from __future__ import annotations

import random

import numpy as np
import pytest
import warp as wp

from ifproc import Emulator

from helpers import apply_loads, random_loads, random_samples, run_blocks
from test_streaming import CFG

CUDA = [d for d in wp.get_devices() if d.is_cuda]


@pytest.mark.skipif(not CUDA, reason="no CUDA device on this machine")
def test_cuda_equals_cpu():
    rng = random.Random(9)
    x = random_samples(CFG, 20_000, rng)
    results = []
    for device in ("cpu", str(CUDA[0])):
        emu = Emulator(CFG, device=device)
        delays, coeffs = random_loads(CFG, 0, emu.outputs_ready(20_000), random.Random(4))
        apply_loads(emu, delays, coeffs)
        results.append(run_blocks(emu, x, [7_777]))
    for k in ("beams", "fir", "coeff", "product"):
        assert np.array_equal(results[0][k], results[1][k]), k
