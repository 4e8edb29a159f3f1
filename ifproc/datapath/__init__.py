"""The datapath: fixed-point formats, the configuration, the stages, the fused kernel, the emulators.

Stages run in the order of docs/fixed-point.md: ``resampler`` (delay register and polyphase
position), ``fir`` (8-tap polyphase FIR), ``coeff`` (c = a + ib from the registers), ``cmul``
(the complex product), ``beam`` (the sum over antennas).  Each module holds the pure-Python
reference function (the executable specification) and its warp twins side by side;
``fused_kernel`` composes the twins into one kernel, ``emulator`` drives it, ``reference``
composes the reference functions.  Imports: only this package, ``ifproc.errors`` and
``ifproc._version`` (see ``ifproc``'s docstring).
"""
