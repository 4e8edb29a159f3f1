"""The block loop every runner shares (the LEO run, the tone run, `ifproc golden`), and its register tee.

One input block at a time:

1. queue the register loads that take effect before the block's last output (``traffic.queue``);
2. the block's input samples (``traffic.stimulus``);
3. process them (``emu.process``);
4. check the result (`check`: e.g. against the pure-Python reference fed the same input);
5. record input and output (`rec`, an ifproc.formats.recorder.Recorder);
6. hand the block to the caller (`on_block`), report progress.

Register traffic is anything with ``queue(n_until)`` and ``stimulus(m_first, n, device)`` that sends
its loads to one sink: an emulator, or a :class:`Tee` of the emulator (first: a load it refuses goes
nowhere else), the reference model, the coverage counter and the recorder, which all take the
emulator's load calls.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol


class Sink(Protocol):
    """What takes register loads: the emulator's two calls (``path`` a path index)."""

    def load_delay(self, path: int, n: int, tau0: int, tau1: int = 0) -> None: ...

    def load_coeff(self, path: int, n: int, a0: int, a1: int, b0: int, b1: int) -> None: ...


class Traffic(Protocol):
    """A scenario's register loads and input samples, produced block by block."""

    def queue(self, n_until: int) -> None:
        """Send every load with an effective output sample below `n_until` to the sink, once."""

    def stimulus(self, m_first: int, n: int, device: str) -> Any:
        """Input samples [m_first, m_first + n) of every stream: (n_streams, n, 2) integer codes."""


class Tee:
    """Forwards register loads to several sinks in order (None entries are left out)."""

    def __init__(self, *sinks: Sink | None):
        self.sinks = [s for s in sinks if s is not None]

    def load_delay(self, path: int, n: int, tau0: int, tau1: int = 0) -> None:
        for s in self.sinks:
            s.load_delay(path, n, tau0, tau1)

    def load_coeff(self, path: int, n: int, a0: int, a1: int, b0: int, b1: int) -> None:
        for s in self.sinks:
            s.load_coeff(path, n, a0, a1, b0, b1)


def run_blocks(
    emu,
    traffic: Traffic,
    n_in: int,
    block: int,
    device: str = "cpu",
    taps: bool = False,
    rec=None,
    check: Callable[[Any, Any], None] | None = None,
    on_block: Callable[[Any, Any], None] | None = None,
    should_stop: Callable[[], str | None] = lambda: None,
    progress: Callable[[float], None] | None = None,
) -> str | None:
    """Feed `n_in` input samples per stream from the emulator's next input sample on, `block` at a time.

    Parameters
    ----------
    emu : Emulator or ReferenceEmulator
        Fresh or carried on; its ``next_input_sample`` is the first sample fed.
    traffic : Traffic
        The register loads (already wired to their sink) and the input samples.
    n_in, block : int
        Input samples per stream in all, and per block.
    taps : bool
        Ask the emulator for the tap stages (fir, coeff, product) besides the beams.
    rec : Recorder, optional
        Gets every input block and its result (its register loads come through the traffic's sink).
    check : callable, optional
        ``check(x, result)`` after each block, before it is recorded: raises to stop the run.
    on_block : callable, optional
        ``on_block(x, result)`` after each block is recorded.
    should_stop : callable
        Polled before each block: a non-empty reason ends the run there.
    progress : callable, optional
        Called with the fraction of the input done after each block.

    Returns
    -------
    str or None
        The stop reason, or None when every block ran.
    """
    m0 = emu.next_input_sample
    for m in range(m0, m0 + n_in, block):
        reason = should_stop()
        if reason:
            return reason
        n = min(block, m0 + n_in - m)
        traffic.queue(emu.outputs_ready(m + n) + 1)
        x = traffic.stimulus(m, n, device)
        r = emu.process(x, taps=taps)
        if check is not None:
            check(x, r)
        if rec is not None:
            rec.input_block(m, x)
            rec.output_block(r)
        if on_block is not None:
            on_block(x, r)
        if progress is not None:
            progress((m - m0 + n) / n_in)
    return None
