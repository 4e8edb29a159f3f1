"""The product: the IF processor datapath as warp kernels.

Per block: one launch appends the input to the history, the fused path kernel
(:mod:`ifproc.path`) runs stages b1-d, the beam kernel sums.  Kernel threads each produce a run of
CHUNK_SAMPLES consecutive outputs; on the CPU the runs are split over `n_threads` host threads
(warp CPU launches are serial but release the GIL).  No result depends on either number.
Input history, the register timelines and the saturation totals persist between calls; arrays stay
on the device.  Results are warp arrays [beam or path][sample][I/Q] of int32 (``.numpy()`` for a
NumPy view, ``.list()`` for a flat list).
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import warp as wp

from .beam import beam_kernel
from .config import Config
from .errors import InputError
from .fixed import requant_params
from .path import PathParams, path_kernel
from .resampler import input_floor
from .stream import INPUT_DTYPES, BlockResult, StreamCore

CHUNK_SAMPLES = 4096  # outputs per kernel thread; results do not depend on it
NO_BAD = 2**62  # first_bad when every sample is in range

_WP_INPUT_TYPES = {name: getattr(wp, name) for name in INPUT_DTYPES.values()}


@wp.kernel(enable_backward=False)
def append_kernel(
    old: wp.array3d(dtype=wp.int32),
    old_offset: wp.int32,  # old[:, old_offset:] becomes out[:, :n_keep]
    fresh: wp.array3d(dtype=Any),
    lo: wp.int64,
    hi: wp.int64,
    out: wp.array3d(dtype=wp.int32),
    chunk: wp.int32,  # columns per kernel thread
    chunk_offset: wp.int32,  # first chunk of this launch
    n_bad: wp.array(dtype=wp.int32),
    first_bad: wp.array(dtype=wp.int64),  # flat index stream * n_new + j of the earliest bad sample
):
    s, c = wp.tid()
    j0 = (c + chunk_offset) * chunk
    j1 = wp.min(j0 + chunk, out.shape[1])
    n_keep = old.shape[1] - old_offset
    for j in range(j0, wp.min(j1, n_keep)):
        out[s, j, 0] = old[s, j + old_offset, 0]
        out[s, j, 1] = old[s, j + old_offset, 1]
    bad = wp.int32(0)
    first = wp.int64(NO_BAD)
    for j in range(wp.max(j0, n_keep), j1):
        k = j - n_keep
        vi = wp.int64(fresh[s, k, 0])  # compare before narrowing: int64 input must not wrap
        vq = wp.int64(fresh[s, k, 1])
        if vi < lo or vi > hi or vq < lo or vq > hi:
            if bad == 0:
                first = wp.int64(s) * wp.int64(fresh.shape[1]) + wp.int64(k)
            bad = bad + 1
        out[s, j, 0] = wp.int32(vi)
        out[s, j, 1] = wp.int32(vq)
    if bad > 0:
        wp.atomic_add(n_bad, 0, bad)
        wp.atomic_min(first_bad, 0, first)


for _t in _WP_INPUT_TYPES.values():
    wp.overload(append_kernel, {"fresh": wp.array3d(dtype=_t)})

_KERNELS = (append_kernel, path_kernel, beam_kernel)


def load_kernels(device: str = "cpu") -> None:
    """Compile (or load from the cache) every kernel module before the first launch."""
    for k in _KERNELS:
        wp.load_module(k.module, device=device)


def default_threads() -> int:
    env = os.environ.get("IFPROC_THREADS")
    return int(env) if env and env.isdigit() and int(env) > 0 else (os.cpu_count() or 1)


class Emulator(StreamCore):
    def __init__(self, config: Config, start_sample: int = 0, device: str | None = None,
                 n_threads: int | None = None):
        super().__init__(config, start_sample)
        self.device = device or "cpu"
        try:
            self._is_cpu = wp.get_device(self.device).is_cpu
        except Exception as e:  # warp raises RuntimeError/ValueError for unknown devices
            raise InputError(f"device: {device!r} is not available ({e})") from None
        if n_threads is not None and (not isinstance(n_threads, int) or isinstance(n_threads, bool)
                                      or not 1 <= n_threads <= 256):
            raise InputError(f"n_threads: {n_threads!r} must be an integer in [1, 256]")
        # A GPU launch is already parallel; host threads only help warp's serial CPU launches.
        self.n_threads = (n_threads or default_threads()) if self._is_cpu else 1
        self._pool = ThreadPoolExecutor(self.n_threads) if self.n_threads > 1 else None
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
        prm = PathParams()
        self._chunk = prm.chunk = CHUNK_SAMPLES  # read once: the launch split and the kernel must agree
        prm.r_num, prm.r_den = cfg.rates.ratio
        prm.frac_bits = cfg.delay.frac_bits
        prm.n_phases = cfg.fir.n_phases
        prm.rate_shift = cfg.delay.rate_shift
        prm.period = cfg.rates.coeff_period_samples
        prm.slope_scale = 1 << cfg.coeff.slope_shift
        prm.rq_fir = requant_params(cfg.adc.frac + cfg.fir.tap_frac, cfg.fir.out)
        prm.rq_coeff = requant_params(cfg.coeff.reg_frac + cfg.coeff.slope_shift, cfg.coeff.out)
        prm.rq_product = requant_params(cfg.fir.out.format.frac + cfg.coeff.out.format.frac, cfg.product)
        self._prm = prm
        self._rq_beam = requant_params(cfg.product.format.frac, cfg.beam)
        self._no_taps = wp.empty((0, 0, 2), dtype=wp.int32, device=self.device)
        # Input history: samples [x_base, m_end); below m0 the reset state is zeros.
        self._x_base = self._history_base(start_sample)
        self._buffers: dict[str, list] = {}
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
            # copy=False: a view of the caller's memory when it is on this device (the CPU)
            return wp.array(samples, dtype=_WP_INPUT_TYPES[INPUT_DTYPES[iface["typestr"]]], device=self.device,
                            copy=not self._is_cpu)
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
        x = self._buffer("x", topo.n_streams, n_keep + n_in, exclude=self._x)
        parts = self._split(x.shape[1], self._chunk)
        n_bad = [wp.zeros(1, dtype=wp.int32, device=dev) for _ in parts]
        first_bad = [wp.full(1, NO_BAD, dtype=wp.int64, device=dev) for _ in parts]

        def append(part: int) -> None:
            first, count = parts[part]
            wp.launch(append_kernel, dim=(topo.n_streams, count), device=dev,
                      inputs=[self._x, wp.int32(offset), new, wp.int64(cfg.adc.min_int), wp.int64(cfg.adc.max_int),
                              x, wp.int32(self._chunk), wp.int32(first), n_bad[part], first_bad[part]])

        if x.shape[1] > 0:
            self._run_parts(append, len(parts))
        bad = [fb.list()[0] for nb, fb in zip(n_bad, first_bad) if nb.list()[0]]
        if bad:
            s, j = divmod(min(bad), n_in)
            raise self._bad_sample(s, j, tuple(wp.clone(new[s:s + 1, j:j + 1, :]).list()))

        n_paths, n_out = len(topo.paths), n_hi - n_lo
        # Returned arrays are new; the product is scratch (reused) unless it is returned as a tap.
        beams = wp.empty((topo.n_beams, n_out, 2), dtype=wp.int32, device=dev)
        if taps:
            product, fir_out, coeff = (wp.empty((n_paths, n_out, 2), dtype=wp.int32, device=dev) for _ in range(3))
        else:
            product, fir_out, coeff = self._buffer("product", n_paths, n_out), self._no_taps, self._no_taps
        beam_acc = self._buffer("beam_acc", topo.n_beams, n_out, dtype=wp.int64)
        parts = self._split(n_out, self._chunk)
        path_sat = [wp.zeros((3, n_paths), dtype=wp.int32, device=dev) for _ in parts]
        beam_sat = [wp.zeros(topo.n_beams, dtype=wp.int32, device=dev) for _ in parts]
        if n_out > 0:
            index_error = wp.zeros(1, dtype=wp.int32, device=dev)
            d_ptr, d_n, d_regs = self._csr(self._delay, n_lo, n_hi, ("tau0", "tau1"))
            c_ptr, c_n, c_regs = self._csr(self._coeff, n_lo, n_hi, ("a0", "a1", "b0", "b1"))
            prm = self._prm
            prm.n_lo, prm.n_out, prm.x_base, prm.store_taps = n_lo, n_out, new_base, int(taps)

            def run(part: int) -> None:
                first, count = parts[part]
                prm_t = _copy_params(prm)
                prm_t.chunk_offset = first
                wp.launch(path_kernel, dim=(n_paths, count), device=dev,
                          inputs=[x, self._path_stream, d_ptr, d_n, d_regs, c_ptr, c_n, c_regs, self._taps, prm_t,
                                  product, fir_out, coeff, path_sat[part], index_error])
                wp.launch(beam_kernel, dim=(topo.n_beams, count), device=dev,
                          inputs=[product, self._beam_ptr, n_out, self._chunk, first, self._rq_beam, beam_acc, beams,
                                  beam_sat[part]])

            self._run_parts(run, len(parts))
            if index_error.list()[0]:
                raise RuntimeError("internal error: an FIR window fell outside the input history "
                                   f"(block starting at output sample {n_lo}); please report this")
        sat = {"fir": [0] * n_paths, "coeff": [0] * n_paths, "product": [0] * n_paths, "beam": [0] * topo.n_beams}
        for ps, bs in zip(path_sat, beam_sat):
            flat = ps.list()
            for k, stage in enumerate(("fir", "coeff", "product")):
                sat[stage] = [a + b for a, b in zip(sat[stage], flat[k * n_paths:(k + 1) * n_paths])]
            sat["beam"] = [a + b for a, b in zip(sat["beam"], bs.list())]
        self._x, self._x_base = x, new_base
        tap_data = {"fir": fir_out, "coeff": coeff, "product": product} if taps else {}
        return BlockResult(n_lo, n_out, beams, tap_data, sat)

    def _buffer(self, name: str, rows: int, cols: int, exclude: wp.array | None = None,
                dtype=wp.int32) -> wp.array:
        """A (rows, cols, 2) view of a buffer kept between blocks (fresh memory costs page faults).
        Two buffers alternate per name, so the one in `exclude` (still being read) is never handed out."""
        pair = self._buffers.setdefault(name, [None, None])
        for i, buf in enumerate(pair):
            if buf is not None and exclude is not None and buf.ptr == exclude.ptr:
                continue
            if buf is None or buf.shape[0] != rows or buf.shape[1] < cols:
                buf = pair[i] = wp.empty((rows, max(cols, 1), 2), dtype=dtype, device=self.device)
            return buf[:, :cols, :]
        raise AssertionError("unreachable: one of two buffers is always free")

    def _run_parts(self, fn, n_parts: int) -> None:
        if self._pool is not None and n_parts > 1:
            list(self._pool.map(fn, range(n_parts)))  # list(): re-raise a thread's exception here
        else:
            for part in range(n_parts):
                fn(part)

    def _split(self, n_items: int, unit: int) -> list[tuple[int, int]]:
        """Contiguous (first, count) ranges in units of `unit` items, one per host thread that has work."""
        n_chunks = -(-n_items // unit)
        n = max(1, min(self.n_threads, n_chunks))
        base, extra = divmod(n_chunks, n)
        out, first = [], 0
        for t in range(n):
            count = base + (t < extra)
            out.append((first, count))
            first += count
        return out

    def close(self) -> None:
        """Stop the host threads (also done when the emulator is garbage collected)."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


def _copy_params(prm: PathParams) -> PathParams:
    out = PathParams()
    for name in PathParams.vars:
        setattr(out, name, getattr(prm, name))
    return out
