"""ifproc: a bit-exact fixed-point emulator of the Allen Telescope Array IF processor.

    from ifproc import Config, Emulator, ReferenceEmulator
    emu = Emulator(Config())           # warp kernels (the product)
    ref = ReferenceEmulator(Config())  # pure-Python integers (the executable specification)

Both take the same register loads (`load_delay`, `load_coeff`) and input blocks (`process`) and
return the same bits.  docs/fixed-point.md specifies every arithmetic step.
"""
from ._version import __version__
from .config import Config, CoeffConfig, DelayConfig, FirConfig, Rates, Topology
from .emulator import Emulator
from .errors import ConfigError, IfprocError, InputError
from .fixed import Format, Overflow, Quantization, Requant
from .reference import ReferenceEmulator
from .stream import BlockResult

__all__ = [
    "__version__", "Config", "CoeffConfig", "DelayConfig", "FirConfig", "Rates", "Topology", "Emulator",
    "ReferenceEmulator", "BlockResult", "ConfigError", "IfprocError", "InputError", "Format", "Overflow",
    "Quantization", "Requant",
]
