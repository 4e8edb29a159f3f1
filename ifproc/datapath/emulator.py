"""The product: the IF processor datapath as warp kernels.

Per block: append_kernel appends the input to the packed history, and the fused kernel
(:mod:`ifproc.datapath.fused_kernel`) runs stages b1-e, from the history to the beams.  Kernel
threads each produce a run of consecutive outputs (CHUNK_SAMPLES at most); on the CPU the runs are split
over `n_threads` host threads (warp CPU launches are serial but release the GIL), each of which
appends the input its runs read and then runs them, without waiting for the others.  No result
depends on either number.
Input history, the register timelines and the saturation totals persist between calls; arrays stay
on the device.  Results are warp arrays [beam or path][sample][I/Q] of int32 (``.numpy()`` for a
NumPy view, ``.list()`` for a flat list).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from operator import attrgetter
from typing import Any, NamedTuple

import warp as wp

from ..errors import InputError, need_int
from ._warp import warp_device
from .config import PATH_POINTS, TAP_STAGES, Config
from .fir import dup_taps, swar_ok, wp_pack_iq
from .fused_kernel import (
    COEFF_FIELDS,
    COEFF_RECORD,
    DELAY_FIELDS,
    DELAY_RECORD,
    ENTRY,
    FIR_ROWS,
    PATH_KERNELS,
    SUM_ADD,
    SUM_FIRST,
    SUM_ROWS,
    TO_BEAM,
    PathParams,
    path_params,
)
from .requant import LANES, clamps, vec8l
from .resampler import input_floor
from .stream import INPUT_DTYPES, LOOKAHEAD_SAMPLES, BlockResult, StreamCore

CHUNK_SAMPLES = 4096  # outputs per kernel thread at most (Emulator._block_chunk); results do not depend on it
NO_BAD = 2**62  # first_bad when every sample is in range

_WP_INPUT_TYPES = {name: getattr(wp, name) for name in INPUT_DTYPES.values()}


# The conversion of fresh samples into packed history words on the CPU, where warp's loop
# stays scalar: the element type comes as its size (one snippet for the four input types, over a
# byte view of the caller's block), so clang vectorizes each width.  Returns the samples outside
# [lo, hi] where `check` is set; on CUDA it returns -1 and does nothing (the kernel's loop runs).
_PACK_SNIPPET = """
#if !defined(__CUDA_ARCH__)
    int64_t* dst = out.data + o;
    int n_bad = 0;
    auto pack = [&](const auto* src) {
        for (int j = j_lo; j < j_hi; j++) {
            int64_t vi = src[f + 2 * (int64_t)j], vq = src[f + 2 * (int64_t)j + 1];
            n_bad += check & ((vi < lo) | (vi > hi) | (vq < lo) | (vq > hi));
            dst[j] = vi + vq * 4294967296LL;
        }
    };
    switch (elem_bytes) {
        case 1: pack((const int8_t*)fresh.data); break;
        case 2: pack((const int16_t*)fresh.data); break;
        case 4: pack((const int32_t*)fresh.data); break;
        default: pack((const int64_t*)fresh.data); break;
    }
    return n_bad;
#else
    return -1;
#endif
"""


@wp.func_native(_PACK_SNIPPET)
def wp_pack_run(
    fresh: wp.array(dtype=wp.uint8),  # the caller's block as bytes: element i at bytes [i * elem_bytes, ...)
    elem_bytes: int,  # 1, 2, 4 or 8: int8 .. int64
    f: wp.int64,  # element index of column 0's I (column j: f + 2 * j, its Q next)
    j_lo: int,  # the columns [j_lo, j_hi)
    j_hi: int,
    check: int,  # 0 or 1: count the samples outside [lo, hi]
    lo: wp.int64,
    hi: wp.int64,
    out: wp.array(dtype=wp.int64),  # column j goes to out[o + j] (wp_pack_iq)
    o: int,
) -> int: ...


@wp.kernel(enable_backward=False)
def append_kernel(
    old: wp.array(dtype=wp.int64),  # the previous history, rows of old_pitch samples
    old_pitch: wp.int32,
    old_offset: wp.int32,  # old row column old_offset becomes column 0 of the new row
    n_keep: wp.int32,  # columns taken from old; the rest come from fresh
    fresh: wp.array(dtype=Any),  # the caller's block, flat [stream * fresh_stride + j * 2 + iq]
    fresh_bytes: wp.array(dtype=wp.uint8),  # the same memory as bytes (wp_pack_run)
    elem_bytes: wp.int32,  # bytes per element of fresh
    fresh_stride: wp.int32,  # elements from one stream's row to the next (2 * n_new if contiguous)
    n_new: wp.int32,
    check: wp.int32,  # 0 when the input type cannot hold values outside [lo, hi]
    lo: wp.int64,
    hi: wp.int64,
    out: wp.array(dtype=wp.int64),  # packed history, rows of n_cols samples
    n_cols: wp.int32,
    chunk: wp.int32,  # columns per kernel thread
    j_first: wp.int32,  # the launch's columns [j_first, j_last) of every stream
    j_last: wp.int32,
    n_chunks: wp.int32,  # chunks in this launch: thread t serves stream t / n_chunks
    n_bad: wp.array(dtype=wp.int32),
    first_bad: wp.array(dtype=wp.int64),  # flat index stream * n_new + j of the earliest bad sample
):
    tid = wp.tid()
    s = tid / n_chunks
    j0 = j_first + (tid - s * n_chunks) * chunk
    j1 = wp.min(j0 + chunk, j_last)
    # while loops: warp's range() loops carry a step sign test and compile to about twice the code
    o = s * n_cols
    d = s * old_pitch + old_offset
    j = j0
    j_old = wp.min(j1, n_keep)
    while j < j_old:
        out[o + j] = old[d + j]
        j = j + 1
    bad = wp.int32(0)
    first = wp.int64(NO_BAD)
    f = s * fresh_stride - n_keep * 2
    j = wp.max(j0, n_keep)
    if wp_pack_run(fresh_bytes, elem_bytes, wp.int64(f), j, j1, check, lo, hi, out, o) == 0:
        j = j1  # converted, and every sample in range; else the loop below converts or finds them
    while j < j1:
        vi = wp.int64(fresh[f + 2 * j])  # compare before narrowing: int64 input must not wrap
        vq = wp.int64(fresh[f + 2 * j + 1])
        if check != 0 and (vi < lo or vi > hi or vq < lo or vq > hi):
            if bad == 0:
                first = wp.int64(s) * wp.int64(n_new) + wp.int64(j - n_keep)
            bad = bad + 1
        out[o + j] = wp_pack_iq(vi, vq)
        j = j + 1
    if bad > 0:
        wp.atomic_add(n_bad, 0, bad)
        wp.atomic_min(first_bad, 0, first)


# The concrete overloads, launched directly: resolving the generic kernel costs ~0.2 ms per launch.
_APPEND = {t: wp.overload(append_kernel, {"fresh": wp.array(dtype=t)}) for t in _WP_INPUT_TYPES.values()}

_KERNELS = (append_kernel, *PATH_KERNELS.values())
INDEX_LIMIT = 2**31 - 1  # kernels index flat arrays with 32-bit integers
STATUS_BAD, STATUS_INDEX, STATUS_SAT = 0, 1, 2  # per-thread status words (see Emulator._compute)


def load_kernels(device: str = "cpu") -> None:
    """Compile (or load from the cache) every kernel module before the first launch."""
    for k in _KERNELS:
        wp.load_module(k.module, device=device)


def default_threads() -> int:
    env = os.environ.get("IFPROC_THREADS")
    return int(env) if env and env.isdigit() and int(env) > 0 else (os.cpu_count() or 1)


class Emulator(StreamCore):
    """The IF processor datapath as warp kernels: the product.

    Bit-identical to :class:`~ifproc.datapath.reference.ReferenceEmulator`.  A stream: queue
    register loads (:meth:`load_delay`, :meth:`load_coeff`), then feed consecutive input blocks to
    :meth:`process`, which returns every output they complete.  The register loads,
    :meth:`process`, :meth:`outputs_ready` and :attr:`saturation_totals` are those of
    :class:`~ifproc.datapath.stream.StreamCore`; results are warp arrays on `device`.

    Parameters
    ----------
    config : Config
        The datapath configuration.
    start_sample : int, optional
        Absolute output sample index of the reset (docs/fixed-point.md section 2): the first
        block starts at input sample q(start_sample); earlier inputs are zeros.
    device : str, optional
        The warp device, e.g. "cpu" (the default) or "cuda:0".
    n_threads : int, optional
        Host threads that share each CPU launch, 1 to 256; default: $IFPROC_THREADS, else every
        core.  Always 1 on a GPU.  Results do not depend on it.
    share_fir : bool, optional
        Compute the position and FIR once for the paths that read the same stream with the same
        delay loads in a block (the beams of one tuning, steered by their coefficients), checked
        exactly per block (default True; :attr:`fir_groups` says what a block shared).  Also an
        attribute, which may change between blocks.  Results do not depend on it.

    Raises
    ------
    InputError
        `config` is not a Config, `start_sample` is outside [0, 2**53), the device is not
        available, `n_threads` is not an integer in [1, 256], or `share_fir` is not a bool.
    """

    def __init__(
        self,
        config: Config,
        start_sample: int = 0,
        device: str | None = None,
        n_threads: int | None = None,
        share_fir: bool = True,
    ):
        super().__init__(config, start_sample)
        self.share_fir = share_fir
        self.device = device or "cpu"
        self._is_cpu = warp_device(self.device).is_cpu
        if n_threads is not None:
            n_threads = need_int(n_threads, "n_threads", 1, 256, error=InputError)
        # A GPU launch is already parallel; host threads only help warp's serial CPU launches.
        self.n_threads = (n_threads or default_threads()) if self._is_cpu else 1
        self._pool = ThreadPoolExecutor(self.n_threads) if self.n_threads > 1 else None
        load_kernels(self.device)
        cfg = config
        topo = cfg.topology
        dev = self.device
        self._taps = wp.array([list(r) for r in cfg.fir_table], dtype=vec8l, device=dev)
        self._taps2 = wp.array(dup_taps(cfg), dtype=wp.int32, device=dev)
        self._stream_of = [topo.stream_index(a, p, t) for a, p, t, _ in topo.paths]
        self._path_stream = wp.array(self._stream_of, dtype=wp.int32, device=dev)
        self._beam_of = [topo.beam_index(p, t, b) for _, p, t, b in topo.paths]
        self._beam_size = [0] * topo.n_beams
        for j in self._beam_of:
            self._beam_size[j] += 1
        self._plan: FirPlan | None = None  # the last block's, reused while the FIR groups stay the same
        self._fir_groups: tuple[int, int] | None = None
        self._chunk = CHUNK_SAMPLES  # read once: the launch split and the kernel must agree
        self._prm = prm = path_params(cfg, self._chunk, swar_ok(cfg), cpu=self._is_cpu)
        # Per launch part (one per host thread, see _run_parts): a parameter struct (its per-block
        # fields set at each launch) and status words [bad input samples, index error, saturations
        # (fir, coeff, product per path; beams)], all parts' words in one array read back once per block.
        self._part_params = [_copy_params(prm) for _ in range(self.n_threads)]
        n_paths = len(topo.paths)
        self._status_width = width = STATUS_SAT + 3 * n_paths + topo.n_beams
        self._status = wp.zeros(self.n_threads * width, dtype=wp.int32, device=dev)
        self._first_bad = wp.full(self.n_threads, NO_BAD, dtype=wp.int64, device=dev)
        self._status_views = [
            {
                STATUS_BAD: self._status[k * width : k * width + 1],
                STATUS_INDEX: self._status[k * width + 1 : k * width + 2],
                STATUS_SAT: self._status[k * width + STATUS_SAT : (k + 1) * width],
            }
            for k in range(self.n_threads)
        ]
        self._first_bad_views = [self._first_bad[k : k + 1] for k in range(self.n_threads)]
        self._scr8 = None
        self._lanes = all(clamps(q) for q in (prm.rq_fir, prm.rq_coeff, prm.rq_product, prm.rq_beam))
        self._no_pairs = wp.empty(0, dtype=wp.int64, device=dev)
        self._no_pairs8 = wp.empty(0, dtype=vec8l, device=dev)
        # Packed input history (ifproc.datapath.fir.wp_pack_iq): one row of x_len samples [x_base, m_end) per
        # stream; below m0 the reset state is zeros.
        self._x_base = self._history_base(self._n_next)  # start_sample as StreamCore checked it (an int)
        self._buffers: dict[str, list] = {}
        self._x_len = self._m0 - self._x_base
        self._x = self._buffer("x", topo.n_streams * self._x_len, wp.int64)
        self._x.zero_()

    @property
    def share_fir(self) -> bool:
        """Whether paths share position/FIR computations (the constructor's `share_fir`); may be
        set between blocks (the next block regroups)."""
        return self._share_fir

    @share_fir.setter
    def share_fir(self, value: bool) -> None:
        if not isinstance(value, bool):
            raise InputError(f"share_fir: {value!r} must be True or False")
        self._share_fir = value

    @property
    def fast_paths(self) -> dict[str, bool]:
        """The exact shortcuts this emulator takes.

        Each gives the same bits as the general code; they only change speed (docs/performance.md).

        Returns
        -------
        dict of str to bool
            "swar": one multiply per FIR tap for I and Q (ifproc.datapath.fir.swar_ok);
            "fir_lanes": on the CPU where ifproc.datapath.fir.fir_lanes_ok holds (swar, and the FIR
            point clamps inside int32), the FIR sums and FIR requantization of eight outputs at
            once in int32 SIMD lanes (ifproc.datapath.fir.wp_fir_lanes_run), and without taps their
            positions in int64 lanes (ifproc.datapath.resampler.wp_positions_run);
            "lanes": the requantizations in SIMD lanes, every requantization point clamps
            (ifproc.datapath.requant.clamps);
            "product_lanes": with lanes on the CPU, coefficient, complex multiply and beam of eight
            outputs at once in int64 SIMD lanes (ifproc.datapath.fused_kernel.wp_product_lanes_run);
            "share_fir": one position/FIR computation per stream and delay timeline, where a
            block's paths allow it (the constructor's `share_fir`; :attr:`fir_groups`).
        """
        return {
            "swar": bool(self._prm.swar),
            "fir_lanes": bool(self._prm.fir_lanes),
            "lanes": self._lanes,
            "product_lanes": bool(self._prm.product_lanes),
            "share_fir": self.share_fir,
        }

    @property
    def fir_groups(self) -> tuple[int, int] | None:
        """(position/FIR computations, paths) per output of the last block that had outputs, None
        before one: the two are equal without sharing (fast_paths["share_fir"])."""
        return self._fir_groups

    def _history_base(self, n: int) -> int:
        """Lowest input sample any output >= n can touch: |tau| < 2**int_bits, window starts at m - 3."""
        return input_floor(n, self.config) - (1 << self.config.delay.int_bits) - 8

    def _as_device_rows(self, samples: Any) -> tuple[wp.array, int, wp.array]:
        """The block as a flat array and its row stride (elements from one stream to the next), a
        view of the caller's memory where it is on this device and each row's (sample, I/Q) part is
        contiguous, as in a slice [:, lo:hi] of a bigger recording.  Also returns the array that
        owns the memory, to be kept alive while kernels read it.  (Dtypes were checked by
        StreamCore._sample_shape.)"""
        if isinstance(samples, wp.array):
            arr = samples if str(samples.device) == self.device else samples.to(self.device)
        elif getattr(samples, "__array_interface__", None) is not None:
            # A view of the caller's host memory (NumPy, ifproc.formats.schema.Samples, ...),
            # copied once when the emulator runs on another device.
            iface = samples.__array_interface__
            dtype = _WP_INPUT_TYPES[INPUT_DTYPES[iface["typestr"]]]
            arr = wp.array(
                ptr=iface["data"][0],
                dtype=dtype,
                shape=tuple(iface["shape"]),
                strides=tuple(iface["strides"]) if iface.get("strides") else None,
                device="cpu",
                copy=False,
            )
            if not self._is_cpu:
                arr = arr.to(self.device)
        else:
            self._check_rows(samples)
            arr = wp.array(samples, dtype=wp.int32, device=self.device)
        n_rows, n, _ = arr.shape
        item = wp.types.type_size_in_bytes(arr.dtype)
        s_row, s_sample, s_iq = arr.strides
        stride = s_row // item if s_row % item == 0 else 0
        if (
            n > 0
            and s_iq == item
            and s_sample == 2 * item
            and stride >= 2 * n
            and (n_rows - 1) * stride + 2 * n <= INDEX_LIMIT
        ):
            view = wp.array(
                ptr=arr.ptr, dtype=arr.dtype, shape=((n_rows - 1) * stride + 2 * n,), device=self.device, copy=False
            )
            return view, stride, arr
        flat = wp.clone(arr).flatten()  # other layouts (and empty blocks): one contiguous copy
        return flat, 2 * n, flat

    def _timeline(self, n_lo: int, n_hi: int) -> tuple[wp.array, int, int, int, list[int]]:
        """The register loads that govern outputs [n_lo, n_hi), in one array (one transfer), laid out
        as the fused kernel reads it (ifproc.datapath.fused_kernel, DELAY_RECORD): per path the index
        of its first delay record, the delay records, per path the index of its first coefficient
        record, the coefficient records.  Returns the array, the offsets of the delay records, the
        coefficient index and the coefficient records, and per path the first path whose FIR sums
        it can reuse (itself without share_fir): the same stream and the same delay records in this
        block, compared exactly (the position is a function of the record and n alone)."""
        data, seg, upd = [0], [], []
        owner, first = [], {}
        for p, loads in enumerate(self._delay):
            k = len(seg)
            for ld in self._active(loads, n_lo, n_hi):
                seg.extend(_delay_record(ld))
            data.append(len(seg) // DELAY_RECORD)
            owner.append(first.setdefault((self._stream_of[p], *seg[k:]), p) if self.share_fir else p)
        upd_ptr = [0]
        for loads in self._coeff:
            for ld in self._active(loads, n_lo, n_hi):
                upd.extend(_coeff_record(ld))
            upd_ptr.append(len(upd) // COEFF_RECORD)
        seg_off = len(data)
        upd_ptr_off = seg_off + len(seg)
        data += seg + upd_ptr + upd
        tl = wp.array(data, dtype=wp.int64, device=self.device)
        return tl, seg_off, upd_ptr_off, upd_ptr_off + len(upd_ptr), owner

    def _fir_plan(self, owner: list[int]) -> FirPlan:
        """The FIR plan (ifproc.datapath.fused_kernel, ENTRY) for these FIR groups (per path, the
        first path of its group), reused while they stay the same.  Groups are the beams linked by
        FIR groups (union-find), in the order of their first path; their FIR groups in the order of
        their first path, each path's products summed into its beam's rows of the slot."""
        if self._plan is not None and self._plan.owner == owner:
            return self._plan
        beam_of, size = self._beam_of, self._beam_size
        root = list(range(len(size)))

        def find(j: int) -> int:
            while root[j] != j:
                root[j] = root[root[j]]
                j = root[j]
            return j

        members: dict[int, list[int]] = {}
        for p, o in enumerate(owner):
            members.setdefault(o, []).append(p)
            a, b = find(beam_of[p]), find(beam_of[o])
            root[max(a, b)] = min(a, b)
        groups: dict[int, list[list[int]]] = {}
        for o, paths in members.items():
            groups.setdefault(find(beam_of[o]), []).append(paths)
        group_ptr, fir_ptr, entries, most = [0], [0], [], 0
        for firs in groups.values():
            rows: dict[int, int] = {}  # beam of several paths -> its first sum row in the slot
            for paths in firs:
                for p in paths:
                    j = beam_of[p]
                    if size[j] == 1:
                        mode, row = TO_BEAM, 0
                    elif j in rows:
                        mode, row = SUM_ADD, rows[j]
                    else:
                        mode, row = SUM_FIRST, rows.setdefault(j, FIR_ROWS + SUM_ROWS * len(rows))
                    entries += (p, j, mode, row)
                fir_ptr.append(len(entries) // ENTRY)
            group_ptr.append(len(fir_ptr) - 1)
            most = max(most, len(rows))
        fir_off = len(group_ptr)
        plan = wp.array(group_ptr + fir_ptr + entries, dtype=wp.int32, device=self.device)
        self._plan = FirPlan(owner, plan, len(groups), len(fir_ptr) - 1, fir_off, fir_off + len(fir_ptr), most)
        return self._plan

    def _check_index_range(self, n_in: int, n_cols: int, n_out: int, taps: bool, plan: FirPlan | None) -> None:
        topo = self.config.topology
        sizes = {
            "input block": 2 * topo.n_streams * n_in,
            "input history": topo.n_streams * n_cols,
            "beam outputs": topo.n_beams * n_out,
        }  # outputs are indexed as (I, Q) pairs
        if taps:
            sizes["taps"] = len(topo.paths) * n_out
        if not self._is_cpu and plan is not None:
            sizes["kernel-thread scratch"] = (
                plan.n_groups * -(-n_out // self._chunk) * plan.slot_rows * self._prm.row_len
            )
        for what, size in sizes.items():
            if size > INDEX_LIMIT:
                raise InputError(
                    f"samples: this block needs {size:,} elements of {what}, more than the "
                    f"{INDEX_LIMIT:,} a kernel indexes with 32-bit integers: split the input into "
                    "smaller blocks"
                )

    def _compute(self, samples: Any, n_in: int, n_lo: int, n_hi: int, taps: bool) -> BlockResult:
        cfg = self.config
        topo = cfg.topology
        dev = self.device
        # Keep only the history that outputs >= n_lo can still reach.
        new_base = self._history_base(n_lo)
        offset = new_base - self._x_base
        n_keep = self._x_len - offset
        n_cols = n_keep + n_in
        n_paths, n_out = len(topo.paths), n_hi - n_lo
        plan = None
        if n_out > 0:
            tl, seg_off, upd_ptr_off, upd_off, owner = self._timeline(n_lo, n_hi)
            plan = self._fir_plan(owner)
        self._check_index_range(n_in, n_cols, n_out, taps, plan)
        new, new_stride, _new_owner = self._as_device_rows(samples)  # new_owner: alive until the kernels ran
        elem_bytes = wp.types.type_size_in_bytes(new.dtype)
        new_bytes = wp.array(ptr=new.ptr, dtype=wp.uint8, shape=(new.shape[0] * elem_bytes,), device=dev, copy=False)
        x = self._buffer("x", topo.n_streams * n_cols, wp.int64, exclude=self._x)
        width = self._status_width
        status, first_bad = self._status, self._first_bad
        status.zero_()
        first_bad.fill_(NO_BAD)
        i32 = wp.int32  # the overloads of append_kernel need typed scalars
        type_bits = 8 * elem_bytes
        check = i32(-(1 << (type_bits - 1)) < cfg.adc.min_int or (1 << (type_bits - 1)) - 1 > cfg.adc.max_int)
        chunk = self._block_chunk(n_out)
        outs = self._split(n_out, chunk)  # per launch part: its chunks of outputs
        cols = self._part_columns(outs, chunk, n_lo, n_out, new_base, n_cols)  # and the columns they read

        beams = wp.empty((topo.n_beams, n_out, 2), dtype=wp.int32, device=dev)
        if taps:
            fir_out, coeff, product, resampler = (
                wp.empty((n_paths, n_out, 2), dtype=wp.int32, device=dev) for _ in range(4)
            )
            tap_views = [v for t in (fir_out, coeff, product) for v in self._pair_views(t)]
            tap_views.append(self._pair_views(resampler)[0])
        else:
            tap_views = [self._no_pairs, self._no_pairs8] * 3 + [self._no_pairs]
        # Scratch slots (ifproc.datapath.fused_kernel): one per launch part on the CPU, one per kernel thread on a GPU.
        slot_rows = plan.slot_rows if plan else FIR_ROWS
        n_slots = len(outs) if self._is_cpu or plan is None else plan.n_groups * max(count for _, count in outs)
        scr = self._buffer("scratch", n_slots * slot_rows * self._prm.row_len, wp.int64)
        if self._scr8 is None or self._scr8.ptr != scr.ptr or self._scr8.shape[0] * LANES != scr.shape[0]:
            self._scr8 = wp.array(ptr=scr.ptr, dtype=vec8l, shape=(scr.shape[0] // LANES,), device=dev, copy=False)
        path_inputs = []
        if n_out > 0:
            path_inputs = [x, self._path_stream, plan.array, tl, self._taps, self._taps2]
            path_arrays = [scr, self._scr8, *self._pair_views(beams), *tap_views]
            kernel = PATH_KERNELS[self._lanes, bool(taps)]

        def work(part: int) -> None:
            """Part `part`: append_kernel for the columns its outputs read, then the path kernel
            unless those columns hold a sample outside the ADC format."""
            j_first, j_last = cols[part]
            if j_last > j_first:
                n_chunks = -(-(j_last - j_first) // self._chunk)
                wp.launch(
                    _APPEND[new.dtype],
                    dim=topo.n_streams * n_chunks,
                    device=dev,
                    inputs=[
                        self._x,
                        i32(self._x_len),
                        i32(offset),
                        i32(n_keep),
                        new,
                        new_bytes,
                        i32(elem_bytes),
                        i32(new_stride),
                        i32(n_in),
                        check,
                        wp.int64(cfg.adc.min_int),
                        wp.int64(cfg.adc.max_int),
                        x,
                        i32(n_cols),
                        i32(self._chunk),
                        i32(j_first),
                        i32(j_last),
                        i32(n_chunks),
                        self._status_views[part][STATUS_BAD],
                        self._first_bad_views[part],
                    ],
                )
            # no path work on input this part found outside the format (the block will be refused)
            if n_out > 0 and not (check and self._status_views[part][STATUS_BAD].numpy()[0]):
                first, count = outs[part]
                prm = self._part_params[part]
                prm.n_lo, prm.n_out, prm.x_base, prm.x_len = n_lo, n_out, new_base, n_cols
                prm.chunk, prm.chunk_offset, prm.n_chunks = chunk, first, count
                prm.seg_off, prm.upd_ptr_off, prm.upd_off = seg_off, upd_ptr_off, upd_off
                prm.plan_fir_off, prm.plan_entry_off = plan.fir_off, plan.entry_off
                prm.slot_rows = slot_rows
                prm.slot_base, prm.slot_step = (part, 0) if self._is_cpu else (0, 1)
                wp.launch(
                    kernel,
                    dim=plan.n_groups * count,
                    device=dev,
                    inputs=[
                        *path_inputs,
                        prm,
                        *path_arrays,
                        self._status_views[part][STATUS_SAT],
                        self._status_views[part][STATUS_INDEX],
                    ],
                )

        self._run_parts(work, len(outs))
        counts = status.list()
        if any(counts[k * width + STATUS_BAD] for k in range(self.n_threads)):
            s, j = divmod(min(first_bad.list()), n_in)
            raise self._bad_sample(s, j, tuple(new[s * new_stride + 2 * j : s * new_stride + 2 * j + 2].list()))
        if any(counts[k * width + STATUS_INDEX] for k in range(self.n_threads)):
            raise RuntimeError(
                "internal error: an FIR window fell outside the input history "
                f"(block starting at output sample {n_lo}); please report this"
            )
        totals = [sum(counts[k * width + i] for k in range(self.n_threads)) for i in range(STATUS_SAT, width)]
        sat_by_stage = {stage: totals[k * n_paths : (k + 1) * n_paths] for k, stage in enumerate(PATH_POINTS)}
        sat_by_stage["beam"] = totals[3 * n_paths :]
        self._x, self._x_base, self._x_len = x, new_base, n_cols
        if plan is not None:
            self._fir_groups = (plan.n_firs, n_paths)
        tap_data = dict(zip(TAP_STAGES, (resampler, fir_out, coeff, product))) if taps else {}
        return BlockResult(n_lo, n_out, beams, tap_data, sat_by_stage)

    def _pair_views(self, arr: wp.array) -> tuple[wp.array, wp.array]:
        """An int32 (n, m, 2) array as int64 (I, Q) pairs, and as vectors of LANES pairs."""
        n_pairs = arr.shape[0] * arr.shape[1]
        return (
            wp.array(ptr=arr.ptr, dtype=wp.int64, shape=(n_pairs,), device=self.device, copy=False),
            wp.array(ptr=arr.ptr, dtype=vec8l, shape=(n_pairs // LANES,), device=self.device, copy=False),
        )

    def _buffer(self, name: str, size: int, dtype, exclude: wp.array | None = None) -> wp.array:
        """A flat view of `size` elements of a buffer kept between blocks (fresh memory costs page
        faults).  Two buffers alternate per name, so the one in `exclude` (still being read) is never
        handed out."""
        pair = self._buffers.setdefault(name, [None, None])
        for i, buf in enumerate(pair):
            if buf is not None and exclude is not None and buf.ptr == exclude.ptr:
                continue
            if buf is None or buf.shape[0] < size:
                buf = pair[i] = wp.empty(max(size, 1), dtype=dtype, device=self.device)
            return buf[:size]
        raise AssertionError("unreachable: one of two buffers is always free")

    def _run_parts(self, fn, n_parts: int) -> None:
        """fn(part) for every part; with host threads each part on its own thread (this one runs
        part 0).  The parts are independent (see _part_columns): none waits for another."""
        if n_parts == 1 or self._pool is None:  # one thread (or after close())
            for part in range(n_parts):
                fn(part)
            return
        futures = [self._pool.submit(fn, part) for part in range(1, n_parts)]
        try:
            fn(0)
        finally:
            # Every launch has ended before process() returns or raises: none writes buffers later.
            # A Ctrl-C during this wait is held until the parts are done.
            interrupt = None
            for f in futures:
                while True:
                    try:
                        f.exception()
                        break
                    except KeyboardInterrupt as e:
                        interrupt = e
            if interrupt is not None:
                raise interrupt
        for f in futures:
            if f.exception() is not None:
                raise f.exception()

    def _block_chunk(self, n_out: int) -> int:
        """Outputs per kernel thread in a block of n_out: CHUNK_SAMPLES, or fewer (a multiple of
        LANES) so that every host thread gets as many chunks as every other (one chunk more or
        less is 1/13 of the work in a 0.5 ms block of the ATA)."""
        n_chunks = -(-n_out // self._chunk)
        if self.n_threads == 1 or n_chunks == 0:
            return self._chunk
        n_chunks = -(-n_chunks // self.n_threads) * self.n_threads
        per_chunk = -(-n_out // n_chunks)
        return min(self._chunk, -(-per_chunk // LANES) * LANES)

    def _part_columns(
        self, outs: list[tuple[int, int]], chunk: int, n_lo: int, n_out: int, x_base: int, n_cols: int
    ) -> list[tuple[int, int]]:
        """Per launch part, the history columns [first, last) that its append_kernel writes: those
        its outputs can read (from _history_base of its first output to its last output's
        lookahead, and no later than where the part before ends), the first part from column 0
        and the last to the end (the history the next block keeps): together every column.  The
        ranges of neighbouring parts overlap where their outputs read the same input; both write
        the same words there, so a part never waits for another."""
        if n_out == 0:
            return [(0, n_cols)]
        cols = []
        for k, (first, count) in enumerate(outs):
            i_lo, i_hi = first * chunk, min(n_out, (first + count) * chunk)
            j_first = 0 if k == 0 else self._history_base(n_lo + i_lo) - x_base
            j_last = (
                n_cols
                if k == len(outs) - 1
                else input_floor(n_lo + i_hi - 1, self.config) + LOOKAHEAD_SAMPLES + 1 - x_base
            )
            if cols:  # no gap: at a high rate ratio no output reads it, but its input is checked
                j_first = min(j_first, cols[-1][1])
            cols.append((max(0, j_first), min(n_cols, j_last)))
        return cols

    def _split(self, n_items: int, unit: int) -> list[tuple[int, int]]:
        """Contiguous (first, count) ranges in units of `unit` items, at most one per part."""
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
        """Stop the host threads (also done when the emulator is garbage collected).

        The emulator stays usable: later blocks run on the calling thread alone.
        """
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None


class FirPlan(NamedTuple):
    """A block's FIR plan (Emulator._fir_plan) and what the launch needs to know of it."""

    owner: list[int]  # per path, the first path of its FIR group: the key the plan is reused for
    array: wp.array  # the plan, laid out as ifproc.datapath.fused_kernel reads it (ENTRY)
    n_groups: int  # kernel threads per run
    n_firs: int  # position/FIR computations per output
    fir_off: int  # PathParams.plan_fir_off
    entry_off: int  # PathParams.plan_entry_off
    most: int  # most beams of several paths in one group: slot_rows = FIR_ROWS + SUM_ROWS * most

    @property
    def slot_rows(self) -> int:
        return FIR_ROWS + SUM_ROWS * self.most


_delay_record = attrgetter(*DELAY_FIELDS)  # a load as its timeline record
_coeff_record = attrgetter(*COEFF_FIELDS)


def _copy_params(prm: PathParams) -> PathParams:
    out = PathParams()
    for name in PathParams.vars:
        setattr(out, name, getattr(prm, name))
    return out
