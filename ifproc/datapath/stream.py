"""Streaming front end shared by the warp emulator and the pure-Python reference.

Both take blocks of 155 MS/s input samples plus timed register loads and keep all state between
calls.  Which output samples a block yields depends only on how many input samples have arrived
in total, never on how they were split into blocks: output n is produced once input sample
q(n) + 5 is in (the highest sample its FIR window can touch at zero delay), so results are
identical whatever the block sizes.

Register loads are validated when queued: loads of one path strictly increase in sample index,
none lies in the past (before the next output sample), values fit their register formats, and
coefficient loads fall on epoch boundaries.  The delay range is checked for every block before any
output is computed, so a failing block changes nothing.
"""

from __future__ import annotations

import array
import bisect
import sys
import threading
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError, as_int, need_int
from .config import MAX_SAMPLE_INDEX, STAGES, Config
from .resampler import delay_register, input_floor

# Accepted sample containers: signed integers, little-endian (array-interface typestr -> name).
INPUT_DTYPES = {"|i1": "int8", "<i2": "int16", "<i4": "int32", "<i8": "int64"}
MAX_BLOCK_SAMPLES = 1 << 30  # input samples per process() call
_BUFFER_CODES = "bhilq"  # the buffer protocol's (struct's) signed integer formats
# The FIR window reaches input sample m + 4 and m can be q(n) + 1 after rounding to the phase grid.
LOOKAHEAD_SAMPLES = 5


class _BufferSamples:
    """A memoryview's samples seen as the emulators read an array: through the array interface
    (the warp emulator) or ``tolist`` (the reference).  A copy in C order, so any view will do."""

    def __init__(self, view: memoryview):
        order, code = view.format[:-1], view.format[-1:]
        if not (code and code in _BUFFER_CODES and order in ("", "@", "=", "<") and sys.byteorder == "little"):
            raise InputError(
                f"samples: memoryview format {view.format!r} is not a little-endian signed integer "
                f"({', '.join(INPUT_DTYPES.values())})"
            )
        self.data = array.array(code, view.tobytes())
        self.shape = tuple(view.shape)
        self._typestr = "|i1" if view.itemsize == 1 else f"<i{view.itemsize}"

    @property
    def __array_interface__(self) -> dict:
        return {
            "data": (self.data.buffer_info()[0], False),
            "shape": self.shape,
            "typestr": self._typestr,
            "strides": None,
            "version": 3,
        }

    def tolist(self) -> list:
        return memoryview(self.data).cast("B").cast(self.data.typecode, self.shape).tolist()


@dataclass(frozen=True)
class DelayLoad:
    n: int  # output sample index at which tau0/tau1 take effect
    tau0: int  # delay.tau0_format code
    tau1: int  # delay.tau1_format code


@dataclass(frozen=True)
class CoeffLoad:
    n: int  # output sample index, a multiple of rates.coeff_period_samples
    a0: int
    a1: int
    b0: int
    b1: int

    @property
    def regs(self) -> tuple[int, int, int, int]:
        return self.a0, self.a1, self.b0, self.b1


def _load_n(ld) -> int:
    return ld.n


@dataclass
class BlockResult:
    """The outputs of one :meth:`StreamCore.process` call.

    Arrays are indexed [beam or path][sample][I/Q] (a, b for 'coeff'): int32 warp arrays of shape
    (rows, n_samples, 2) from :class:`~ifproc.datapath.emulator.Emulator`, nested lists of (I, Q)
    tuples from :class:`~ifproc.datapath.reference.ReferenceEmulator`.

    Parameters
    ----------
    first_sample : int
        Absolute output sample index of element 0.
    n_samples : int
        Output samples in this block (0 when the input did not complete one).
    beams : array
        Every beam, in beam index order (``Topology.beam_index``).
    taps : dict of str to array
        Only if the call asked for taps: 'resampler', 'fir', 'coeff' and 'product'
        (config.TAP_STAGES), each per path in path order (``Topology.paths``), pairs like the
        others ('resampler': u = (m - q(n)) * n_phases + phase and tau(n), docs/fixed-point.md
        section 4); empty otherwise.
    saturation : dict of str to list of int
        Saturated components in this block per requantization point (config.STAGES): per path
        for 'fir', 'coeff', 'product', per beam for 'beam'.
    """

    first_sample: int
    n_samples: int
    beams: Any
    taps: dict[str, Any] = field(default_factory=dict)
    saturation: dict[str, list[int]] = field(default_factory=dict)


def _first_out_of_range(ld: DelayLoad, start: int, stop: int, tau_max: int, shift: int) -> int | None:
    """First n in [start, stop] where tau leaves [0, tau_max], or None (tau is monotonic in a load)."""
    if not 0 <= ld.tau0 + ((ld.tau1 * (start - ld.n)) >> shift) <= tau_max:
        return start  # already outside at the first sample (tau is monotonic from there on)
    if ld.tau1 == 0:
        return None
    if ld.tau1 < 0:  # floor(tau1*dn / 2**shift) < -tau0  <=>  tau1*dn <= -tau0*2**shift - 1
        dn = -(-((ld.tau0 << shift) + 1) // -ld.tau1)
    else:  # floor(tau1*dn / 2**shift) > tau_max - tau0  <=>  tau1*dn >= (tau_max - tau0 + 1) * 2**shift
        dn = -(-((tau_max - ld.tau0 + 1) << shift) // ld.tau1)
    n = max(start, ld.n + dn)
    return n if n <= stop else None


class StreamCore:
    """Register timelines, validation and block bookkeeping; subclasses implement `_compute`.

    The public methods below are those of both emulators.

    Attributes
    ----------
    config : Config
        The configuration the emulator was built with.
    saturation_totals : dict of str to list of int
        Saturated components since reset per requantization point (config.STAGES), per path for
        'fir', 'coeff', 'product' and per beam for 'beam', like hardware status registers: the sum
        of every block's :attr:`BlockResult.saturation`.
    """

    def __init__(self, config: Config, start_sample: int = 0):
        if not isinstance(config, Config):
            raise InputError(f"config: expected an ifproc.Config, got {type(config).__name__}")
        start_sample = need_int(start_sample, "start_sample", 0, MAX_SAMPLE_INDEX, error=InputError)
        self.config = config
        self._busy = threading.Lock()
        topo = config.topology
        self._n_next = start_sample
        self._m0 = input_floor(start_sample, config)
        self._m_end = self._m0
        n_paths = len(topo.paths)
        # Reset state: zero delay, zero coefficients.  A user load at start_sample supersedes it.
        self._delay = [[DelayLoad(start_sample, 0, 0)] for _ in range(n_paths)]
        self._coeff = [[CoeffLoad(start_sample, 0, 0, 0, 0)] for _ in range(n_paths)]
        self._user_loaded = [[False, False] for _ in range(n_paths)]
        self.saturation_totals = {s: [0] * (topo.n_beams if s == "beam" else n_paths) for s in STAGES}

    # -- addressing -------------------------------------------------------------------------------
    @property
    def next_output_sample(self) -> int:
        """Absolute index of the next output sample the emulator will produce."""
        return self._n_next

    @property
    def next_input_sample(self) -> int:
        """Absolute index of the input sample the next block must start with."""
        return self._m_end

    def path_index(self, path: Any) -> int:
        """The index of a path (into ``Topology.paths``, the tap arrays and saturation counts).

        Parameters
        ----------
        path : int or tuple
            A path index, or (antenna, pol, tuning, beam) with pol as an index or a name.

        Returns
        -------
        int
            The path index.

        Raises
        ------
        InputError
            An index out of range, or a tuple that names no path of this topology.
        """
        topo = self.config.topology
        index = as_int(path)
        if index is not None:
            if not 0 <= index < len(topo.paths):
                raise InputError(f"path: index {index} is outside [0, {len(topo.paths) - 1}]")
            return index
        if isinstance(path, tuple) and len(path) == 4:
            fields = list(path)
            if isinstance(fields[1], str):
                if fields[1] not in topo.pols:
                    raise InputError(f"path: pol {fields[1]!r} is not one of {list(topo.pols)}")
                fields[1] = topo.pols.index(fields[1])
            key = tuple(as_int(v) for v in fields)
            for name, v, k in zip(("antenna", "pol", "tuning", "beam"), path, key, strict=True):
                if k is None:
                    raise InputError(f"path: {path!r}: the {name} {v!r} is not an integer index")
            if key in topo.path_index:
                return topo.path_index[key]
            raise InputError(
                f"path: {path!r} does not exist in this topology (antenna not in that beam's subset, "
                f"or an index out of range)"
            )
        raise InputError(f"path: {path!r} must be an index or (antenna, pol, tuning, beam)")

    # -- register loads -------------------------------------------------------------------------------
    def _check_load_time(self, p: int, n_in: Any, loads: list, kind: str) -> int:
        name = self.config.topology.path_name(self.config.topology.paths[p])
        n = as_int(n_in)
        if n is None or not 0 <= n <= MAX_SAMPLE_INDEX:
            raise InputError(f"{name}: {kind} load sample index {n_in!r} must be an integer in [0, {MAX_SAMPLE_INDEX}]")
        if n < self._n_next:
            raise InputError(
                f"{name}: {kind} load at output sample {n} is in the past (next output sample is {self._n_next})"
            )
        kind_idx = 0 if kind == "delay" else 1
        if self._user_loaded[p][kind_idx] and n <= loads[-1].n:
            raise InputError(
                f"{name}: {kind} load at output sample {n} is out of order "
                f"(previous load at {loads[-1].n}; loads must strictly increase)"
            )
        return n

    def _check_reg(self, p: int, field_name: str, value_in: Any, fmt) -> int:
        value = as_int(value_in)
        if value is None or not fmt.contains(value):
            value = value_in
            name = self.config.topology.path_name(self.config.topology.paths[p])
            raise InputError(
                f"{name}: {field_name} = {value!r} does not fit {fmt.describe()} "
                f"(integer code in [{fmt.min_int}, {fmt.max_int}])"
            )
        return value

    def load_delay(self, path: Any, n: int, tau0: int, tau1: int = 0) -> None:
        """Queue a delay load: from output sample n on, tau(n') = tau0 + floor(tau1 * (n' - n) / 2**rate_shift).

        The load holds until the path's next delay load (docs/fixed-point.md sections 3 and 4).

        Parameters
        ----------
        path : int or tuple
            The path, as :meth:`path_index` accepts it.
        n : int
            Absolute output sample index at which the load takes effect: not before
            :attr:`next_output_sample`, and after the path's previous delay load.
        tau0 : int
            Delay register code, ``Config.delay.tau0_format`` (input samples, frac_bits fractional bits).
        tau1 : int, optional
            Delay rate code, ``Config.delay.tau1_format`` (input samples per output sample); 0: a fixed delay.

        Raises
        ------
        InputError
            An unknown path, a load time in the past, out of order or outside [0, 2**53), or a code that
            does not fit its register format.  The queue is unchanged.
        """
        p = self.path_index(path)
        n = self._check_load_time(p, n, self._delay[p], "delay")
        tau0 = self._check_reg(p, "tau0", tau0, self.config.delay.tau0_format)
        tau1 = self._check_reg(p, "tau1", tau1, self.config.delay.tau1_format)
        self._delay[p].append(DelayLoad(n, tau0, tau1))
        self._user_loaded[p][0] = True

    def load_coeff(self, path: Any, n: int, a0: int, a1: int, b0: int, b1: int) -> None:
        """Queue a coefficient load for the epoch that starts at output sample n.

        From there c = a + ib with a = a0 + a1 * t, b = b0 + b1 * t, t counting output samples since
        the epoch began; the registers hold until the path's next coefficient load (docs/fixed-point.md
        sections 3 and 6).

        Parameters
        ----------
        path : int or tuple
            The path, as :meth:`path_index` accepts it.
        n : int
            Absolute output sample index, a multiple of ``Config.rates.coeff_period_samples``: not
            before :attr:`next_output_sample`, and after the path's previous coefficient load.
        a0 : int
            Register code of a, ``Config.coeff.c0_format``.
        a1 : int
            Slope of a per output sample, ``Config.coeff.c1_format``.
        b0 : int
            Register code of b, ``Config.coeff.c0_format``.
        b1 : int
            Slope of b per output sample, ``Config.coeff.c1_format``.

        Raises
        ------
        InputError
            An unknown path, a load time in the past, out of order, outside [0, 2**53) or off an
            epoch boundary, or a code that does not fit its register format.  The queue is unchanged.
        """
        p = self.path_index(path)
        n = self._check_load_time(p, n, self._coeff[p], "coefficient")
        period = self.config.rates.coeff_period_samples
        if n % period:
            name = self.config.topology.path_name(self.config.topology.paths[p])
            raise InputError(
                f"{name}: coefficient load at output sample {n} is not on an epoch boundary "
                f"(rates.coeff_period_samples = {period}; next boundary {-(-n // period) * period})"
            )
        c = self.config.coeff
        a0, a1, b0, b1 = (
            self._check_reg(p, fname, v, fmt)
            for fname, v, fmt in (
                ("a0", a0, c.c0_format),
                ("a1", a1, c.c1_format),
                ("b0", b0, c.c0_format),
                ("b1", b1, c.c1_format),
            )
        )
        self._coeff[p].append(CoeffLoad(n, a0, a1, b0, b1))
        self._user_loaded[p][1] = True

    # -- blocks -------------------------------------------------------------------------------------
    def outputs_ready(self, m_end: int) -> int:
        """How far the outputs reach once the input up to a given sample has arrived.

        Output n needs input sample q(n) + 5 (docs/fixed-point.md section 10), whatever the delay.

        Parameters
        ----------
        m_end : int
            One past the last absolute input sample index supplied.

        Returns
        -------
        int
            One past the last output sample computable from inputs [.., m_end), at least
            :attr:`next_output_sample`.
        """
        m = as_int(m_end)
        if m is None:
            raise InputError(f"m_end: {m_end!r} must be an integer input sample index")
        m_end = m
        r_num, r_den = self.config.rates.ratio
        # largest n with q(n) + LOOKAHEAD <= m_end - 1  <=>  n * r_num < r_den * (m_end - LOOKAHEAD)
        n_hi = (r_den * (m_end - LOOKAHEAD_SAMPLES) - 1) // r_num + 1
        return max(n_hi, self._n_next)

    @staticmethod
    def _active(loads: list, n_lo: int, n_hi: int) -> list:
        """The loads that govern some sample of [n_lo, n_hi): the one active at n_lo and later ones.
        Loads are sorted by n (load_delay/load_coeff enforce it), so this bisects: a long queue of
        future loads costs nothing per block."""
        first = max(0, bisect.bisect_right(loads, n_lo, key=_load_n) - 1)
        end = bisect.bisect_left(loads, n_hi, lo=first + 1, key=_load_n)
        return loads[first : max(end, first + 1)]

    def _check_delay_range(self, n_lo: int, n_hi: int) -> None:
        cfg = self.config
        tau_max = cfg.delay.tau0_format.max_int
        scale = 1 << cfg.delay.frac_bits
        for p, loads in enumerate(self._delay):
            act = self._active(loads, n_lo, n_hi)
            for i, ld in enumerate(act):
                start = max(ld.n, n_lo)
                stop = (act[i + 1].n if i + 1 < len(act) else n_hi) - 1
                if stop < start:
                    continue
                bad = _first_out_of_range(ld, start, stop, tau_max, cfg.delay.rate_shift)
                if bad is not None:
                    tau = delay_register(bad, ld.n, ld.tau0, ld.tau1, cfg)
                    name = cfg.topology.path_name(cfg.topology.paths[p])
                    raise InputError(
                        f"{name}: delay register {tau / scale:.6f} input samples (code {tau}) at output "
                        f"sample {bad} is outside [0, {tau_max / scale:.6f}] (delay.int_bits = "
                        f"{cfg.delay.int_bits}); it follows from the delay load at sample {ld.n}"
                    )

    def _sample_shape(self, samples: Any) -> tuple[int, int, int]:
        shape = getattr(samples, "shape", None)
        iface = getattr(samples, "__array_interface__", None)
        wp_dtype = getattr(getattr(samples, "dtype", None), "__name__", None)
        if iface is not None and iface.get("typestr") not in INPUT_DTYPES:
            raise InputError(
                f"samples: dtype {iface.get('typestr')!r} is not a little-endian signed integer "
                f"({', '.join(INPUT_DTYPES.values())})"
            )
        if iface is None and shape is not None and wp_dtype not in INPUT_DTYPES.values():
            raise InputError(f"samples: dtype {wp_dtype} is not one of {', '.join(INPUT_DTYPES.values())}")
        if shape is None:
            if not isinstance(samples, (list, tuple)):
                raise InputError(f"samples: expected an array of shape (n_streams, n, 2), got {type(samples).__name__}")
            try:
                shape = (
                    len(samples),
                    len(samples[0]) if samples else 0,
                    len(samples[0][0]) if samples and samples[0] else 2,
                )
            except TypeError:
                raise InputError("samples: expected nested lists of shape (n_streams, n, 2)") from None
        shape = tuple(shape)
        n_streams = self.config.topology.n_streams
        if len(shape) != 3 or shape[0] != n_streams or shape[2] != 2:
            raise InputError(
                f"samples: shape {shape} must be (n_streams = {n_streams}, n, 2): one row per "
                f"(antenna, pol, tuning), I and Q last"
            )
        if shape[1] > MAX_BLOCK_SAMPLES:
            raise InputError(
                f"samples: {shape[1]} samples in one block; at most {MAX_BLOCK_SAMPLES} "
                "(kernels index blocks with 32-bit integers): split the input"
            )
        if self._m_end + shape[1] > MAX_SAMPLE_INDEX:
            raise InputError(f"samples: input sample index would pass {MAX_SAMPLE_INDEX}")
        return shape

    def _check_rows(self, rows: list) -> None:
        """Nested-list input: rows of equal length, (I, Q) pairs, every component an integer (NumPy's
        too, not a bool) within the ADC format."""
        fmt = self.config.adc
        n = len(rows[0]) if rows else 0
        for s, row in enumerate(rows):
            if not isinstance(row, (list, tuple)):
                raise InputError(f"samples: stream {s}: {row!r} is not a list of (I, Q) pairs")
            if len(row) != n:
                raise InputError(f"samples: stream {s} holds {len(row)} samples, stream 0 {n}: a ragged block")
            for j, iq in enumerate(row):
                if not isinstance(iq, (list, tuple)) or len(iq) != 2:
                    raise InputError(f"samples: stream {s}, block offset {j}: {iq!r} is not an (I, Q) pair")
                for v in iq:
                    code = as_int(v)
                    if code is None or not fmt.contains(code):
                        raise self._bad_sample(s, j, v)

    def _bad_sample(self, stream: int, offset: int, value: Any) -> InputError:
        topo = self.config.topology
        t = stream % topo.n_tunings
        p = (stream // topo.n_tunings) % len(topo.pols)
        a = stream // (topo.n_tunings * len(topo.pols))
        fmt = self.config.adc
        return InputError(
            f"samples: stream {stream} (antenna {a}, pol {topo.pols[p]}, tuning {t}), input sample "
            f"{self._m_end + offset} (block offset {offset}): value {value!r} is outside the ADC "
            f"format {fmt.describe()} [{fmt.min_int}, {fmt.max_int}]"
        )

    def process(self, samples: Any, taps: bool = False) -> BlockResult:
        """Consume the next block of input samples and return every output now computable.

        Blocks continue one another (the first starts at input sample :attr:`next_input_sample`);
        the outputs do not depend on how the input is cut into blocks.  One block at a time: an
        emulator is a stream, and a second call while one runs (from another thread) is refused.

        Parameters
        ----------
        samples : array
            Shape (n_streams, n, 2), stream index ``Topology.stream_index``, I and Q last: int8,
            int16, int32 or int64 codes of the ADC format, as a NumPy array (or any object with the
            array interface), a warp array, a memoryview (copied), or nested lists.
        taps : bool, optional
            Also return the per-path FIR, coefficient and product outputs.

        Returns
        -------
        BlockResult
            Outputs [:attr:`next_output_sample` before the call, :meth:`outputs_ready`), their
            saturation counts (also added to :attr:`saturation_totals`) and, if asked, the taps.

        Raises
        ------
        InputError
            A wrong shape or dtype, a sample outside the ADC format, a delay register leaving its
            range in this block, a block too large to index, or a second concurrent call.  The
            emulator's state is unchanged.
        """
        if not isinstance(taps, bool) and type(taps).__name__ != "bool_":  # NumPy's bool too
            raise InputError(f"taps: {taps!r} must be True or False")
        taps = bool(taps)
        if not self._busy.acquire(blocking=False):
            raise InputError(
                "process: this emulator is already processing a block (called from two threads "
                "at once?); use one emulator per thread"
            )
        try:
            return self._process(_BufferSamples(samples) if isinstance(samples, memoryview) else samples, taps)
        finally:
            self._busy.release()

    def _process(self, samples: Any, taps: bool) -> BlockResult:
        shape = self._sample_shape(samples)
        n_lo = self._n_next
        m_end = self._m_end + shape[1]
        n_hi = self.outputs_ready(m_end)
        self._check_delay_range(n_lo, n_hi)
        result = self._compute(samples, shape[1], n_lo, n_hi, taps)  # raises before changing state
        self._m_end = m_end
        self._n_next = n_hi
        for loads in (*self._delay, *self._coeff):
            del loads[: max(0, bisect.bisect_right(loads, n_hi, key=_load_n) - 1)]  # the one active at n_hi stays
        for s in STAGES:
            tot = self.saturation_totals[s]
            for i, v in enumerate(result.saturation[s]):
                tot[i] += v
        return result

    def _compute(self, samples: Any, n_in: int, n_lo: int, n_hi: int, taps: bool) -> BlockResult:
        raise NotImplementedError
