"""The cocotb kit: drives an RTL implementation of the datapath from an exported testbench directory
and compares its outputs with the golden vectors, bit for bit (docs/rtl.md).

* :mod:`ifproc.formats.tbdir` (the one module of ``ifproc.formats`` the kit imports) reads the
  directory that ``ifproc export --format testbench`` writes (manifest, hex samples,
  register-load words, saturation counters) with the standard library only; the kit never opens
  the MCAP file.
* :mod:`~ifproc.testbench.kit` holds the cocotb components: the ADC stream driver (one sample of
  every stream per clock), the register-load driver, the output monitor and scoreboard that
  names the first mismatch by stage, path or beam and sample index, and the saturation check.
* :mod:`~ifproc.testbench.cocotb_test` is the cocotb test module the simulator runs;
  :mod:`~ifproc.testbench.runner` builds and runs it under Icarus Verilog
  (``python -m ifproc.testbench TB_DIR``).

Only :mod:`~ifproc.testbench.kit` and :mod:`~ifproc.testbench.cocotb_test` import cocotb (at run
time, inside the simulator); nothing here imports numpy, warp or mcap.
"""
