"""Golden-vector files: the MCAP format (``schema``), ``recorder``, ``reader``, ``export``, ``verify``
(its outcome: ``report``); the testbench directory (``testbench`` writes it, ``hdl`` its
configuration packages, ``tbdir`` its format and its one reader).

docs/mcap.md documents the format.  These modules import no kernel and not warp: the recorder
takes any array with ``__array_interface__`` (warp CPU arrays, NumPy arrays, the reader's
blocks) and the reader hands out :class:`ifproc.formats.schema.Samples` buffers, which the
emulators accept as input.
"""
