"""The product: the IF processor datapath as warp kernels, one launch per stage per block.

Input history, the register timelines and the saturation totals persist between calls; arrays stay
on the device.  Results are warp arrays [beam or path][sample][I/Q] of int32 (``.numpy()`` for a
NumPy view, ``.list()`` for a flat list).
"""
from __future__ import annotations

from typing import Any

import warp as wp

from . import _warp
from .beam import beam_kernel
from .cmul import cmul_kernel
from .coeff import coeff_kernel
from .config import Config
from .errors import InputError
from .fir import delay_fir_kernel
from .fixed import requant_params
from .resampler import input_floor
from .stream import INPUT_DTYPES, BlockResult, StreamCore

CHUNK_SAMPLES = 4096  # outputs per kernel thread; results do not depend on it

_WP_INPUT_TYPES = {name: getattr(wp, name) for name in INPUT_DTYPES.values()}


@wp.kernel(enable_backward=False)
def append_kernel(
    old: wp.array3d(dtype=wp.int32),
    old_offset: wp.int64,  # old[:, old_offset:] becomes out[:, :n_keep]
    fresh: wp.array3d(dtype=Any),
    lo: wp.int64,
    hi: wp.int64,
    out: wp.array3d(dtype=wp.int32),
    n_bad: wp.array(dtype=wp.int32),
    first_bad: wp.array(dtype=wp.int64),  # flat index stream * n_new + j of the earliest bad sample
):
    s, j = wp.tid()
    n_keep = wp.int64(old.shape[1]) - old_offset
    jj = wp.int64(j)
    if jj < n_keep:
        out[s, j, 0] = old[s, int(jj + old_offset), 0]
        out[s, j, 1] = old[s, int(jj + old_offset), 1]
    else:
        k = int(jj - n_keep)
        vi = wp.int64(fresh[s, k, 0])  # compare before narrowing: int64 input must not wrap
        vq = wp.int64(fresh[s, k, 1])
        if vi < lo or vi > hi or vq < lo or vq > hi:
            wp.atomic_add(n_bad, 0, 1)
            wp.atomic_min(first_bad, 0, wp.int64(s) * wp.int64(fresh.shape[1]) + wp.int64(k))
        out[s, j, 0] = wp.int32(vi)
        out[s, j, 1] = wp.int32(vq)


for _t in _WP_INPUT_TYPES.values():
    wp.overload(append_kernel, {"fresh": wp.array3d(dtype=_t)})

_KERNELS = (append_kernel, delay_fir_kernel, coeff_kernel, cmul_kernel, beam_kernel)


def load_kernels(device: str = "cpu") -> None:
    """Compile (or load from the cache) every kernel module before the first launch."""
    for k in _KERNELS:
        wp.load_module(k.module, device=device)


class Emulator(StreamCore):
    def __init__(self, config: Config, start_sample: int = 0, device: str | None = None):
        super().__init__(config, start_sample)
        self.device = _warp.device(device)
        try:
            wp.get_device(self.device)
        except Exception as e:  # warp raises RuntimeError/ValueError for unknown devices
            raise InputError(f"device: {device!r} is not available ({e})") from None
        load_kernels(self.device)
        cfg = config
        topo = cfg.topology
        self._taps = wp.array([list(r) for r in cfg.fir_table], dtype=wp.int32, device=self.device)
        self._path_stream = wp.array([topo.stream_index(a, p, t) for a, p, t, _ in topo.paths],
                                     dtype=wp.int32, device=self.device)
        ptr, count = [0], 0
        for j in range(topo.n_beams):
            count += sum(1 for a, p, t, b in topo.paths if topo.beam_index(p, t, b) == j)
            ptr.append(count)
        self._beam_ptr = wp.array(ptr, dtype=wp.int32, device=self.device)
        self._rq_fir = requant_params(cfg.adc.frac + cfg.fir.tap_frac, cfg.fir.out)
        self._rq_coeff = requant_params(cfg.coeff.reg_frac + cfg.coeff.slope_shift, cfg.coeff.out)
        self._rq_product = requant_params(cfg.fir.out.format.frac + cfg.coeff.out.format.frac, cfg.product)
        self._rq_beam = requant_params(cfg.product.format.frac, cfg.beam)
        # Input history: samples [x_base, m_end); below m0 the reset state is zeros.
        self._x_base = self._history_base(start_sample)
        self._x = wp.zeros((topo.n_streams, self._m0 - self._x_base, 2), dtype=wp.int32, device=self.device)

    def _history_base(self, n: int) -> int:
        """Lowest input sample any output >= n can touch: |tau| < 2**int_bits, window starts at m - 3."""
        return input_floor(n, self.config) - (1 << self.config.delay.int_bits) - 8

    def _as_device_array(self, samples: Any) -> wp.array:
        """Zero-copy where possible; dtypes were checked by StreamCore._sample_shape."""
        if isinstance(samples, wp.array):
            return samples if str(samples.device) == self.device else samples.to(self.device)
        iface = getattr(samples, "__array_interface__", None)
        if iface is not None:
            return wp.array(samples, dtype=_WP_INPUT_TYPES[INPUT_DTYPES[iface["typestr"]]], device=self.device)
        self._check_rows(samples)
        return wp.array(samples, dtype=wp.int32, device=self.device)

    def _csr(self, timelines: list, n_lo: int, n_hi: int, fields: tuple[str, ...]):
        ptr, ns, vals = [0], [], []
        for loads in timelines:
            act = self._active(loads, n_lo, n_hi)
            ns.extend(ld.n for ld in act)
            vals.extend([getattr(ld, f) for f in fields] for ld in act)
            ptr.append(len(ns))
        dev = self.device
        return (wp.array(ptr, dtype=wp.int32, device=dev), wp.array(ns, dtype=wp.int64, device=dev),
                wp.array(vals, dtype=wp.int64, device=dev))

    def _compute(self, samples: Any, n_in: int, n_lo: int, n_hi: int, taps: bool) -> BlockResult:
        cfg = self.config
        topo = cfg.topology
        dev = self.device
        new = self._as_device_array(samples)
        # Keep only the history that outputs >= n_lo can still reach.
        new_base = self._history_base(n_lo)
        offset = new_base - self._x_base
        n_keep = self._x.shape[1] - offset
        x = wp.empty((topo.n_streams, n_keep + n_in, 2), dtype=wp.int32, device=dev)
        n_bad = wp.zeros(1, dtype=wp.int32, device=dev)
        first_bad = wp.full(1, 2**62, dtype=wp.int64, device=dev)
        if x.shape[1] > 0:
            wp.launch(append_kernel, dim=(topo.n_streams, n_keep + n_in), device=dev,
                      inputs=[self._x, wp.int64(offset), new, wp.int64(cfg.adc.min_int), wp.int64(cfg.adc.max_int), x,
                              n_bad, first_bad])
        if n_bad.list()[0]:
            flat = first_bad.list()[0]
            s, j = divmod(flat, n_in)
            raise self._bad_sample(s, j, tuple(wp.clone(new[s:s + 1, j:j + 1, :]).list()))

        n_paths, n_out = len(topo.paths), n_hi - n_lo
        n_chunks = -(-n_out // CHUNK_SAMPLES)
        fir_out = wp.empty((n_paths, n_out, 2), dtype=wp.int32, device=dev)
        coeff = wp.empty((n_paths, n_out, 2), dtype=wp.int32, device=dev)
        product = wp.empty((n_paths, n_out, 2), dtype=wp.int32, device=dev)
        beams = wp.empty((topo.n_beams, n_out, 2), dtype=wp.int32, device=dev)
        sat = {s: wp.zeros(topo.n_beams if s == "beam" else n_paths, dtype=wp.int32, device=dev)
               for s in ("fir", "coeff", "product", "beam")}
        if n_out > 0:
            index_error = wp.zeros(1, dtype=wp.int32, device=dev)
            r_num, r_den = cfg.rates.ratio
            d_ptr, d_n, d_regs = self._csr(self._delay, n_lo, n_hi, ("tau0", "tau1"))
            wp.launch(delay_fir_kernel, dim=(n_paths, n_chunks), device=dev,
                      inputs=[x, new_base, self._path_stream, d_ptr, d_n, d_regs, self._taps,
                              n_lo, n_out, CHUNK_SAMPLES, r_num, r_den, cfg.delay.frac_bits, cfg.fir.n_phases,
                              cfg.delay.rate_shift, self._rq_fir, fir_out, sat["fir"], index_error])
            c_ptr, c_n, c_regs = self._csr(self._coeff, n_lo, n_hi, ("a0", "a1", "b0", "b1"))
            wp.launch(coeff_kernel, dim=(n_paths, n_chunks), device=dev,
                      inputs=[c_ptr, c_n, c_regs, n_lo, n_out, CHUNK_SAMPLES, cfg.rates.coeff_period_samples,
                              cfg.coeff.slope_shift, self._rq_coeff, coeff, sat["coeff"]])
            wp.launch(cmul_kernel, dim=(n_paths, n_chunks), device=dev,
                      inputs=[fir_out, coeff, n_out, CHUNK_SAMPLES, self._rq_product, product, sat["product"]])
            wp.launch(beam_kernel, dim=(topo.n_beams, n_chunks), device=dev,
                      inputs=[product, self._beam_ptr, n_out, CHUNK_SAMPLES, self._rq_beam, beams, sat["beam"]])
            if index_error.list()[0]:
                raise RuntimeError("internal error: an FIR window fell outside the input history "
                                   f"(block starting at output sample {n_lo}); please report this")
        self._x, self._x_base = x, new_base
        tap_data = {"fir": fir_out, "coeff": coeff, "product": product} if taps else {}
        return BlockResult(n_lo, n_out, beams, tap_data, {s: a.list() for s, a in sat.items()})
