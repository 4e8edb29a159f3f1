"""Host-side software that feeds the IF processor, by feature over a shared model.

    from host.model.geometry import ata42, ata350          # ENU positions and fibre delays
    from host.model.sky import CelestialSource, PolarLeo   # the source and the LEO
    from host.model.weights import NullBand, null_weights  # steering plus wideband nulls
    from host.model.streams import Tracking, register_streams  # the loads ifproc.Emulator consumes
    from host.scenario import load_scenario                # the scenario vocabulary
    from host.paper.report import main                     # the paper's analysis (needs matplotlib)

The packages, lowest first; each imports only the standard library, numpy, ifproc, itself and
the packages named on its line (tests/test_layout.py checks it, lazy imports included):

* :mod:`host.model`: geometry, sky, delays, weights, streams and the ATA data: numpy, and of ifproc
  only ``ifproc.errors`` (its checks and error types, standard library only);
* :mod:`host.scenario` (+ ``host/scenarios/``): the scenario vocabulary; model;
* :mod:`host.blocks`: the block loop every runner shares and the register tee; nothing of host;
* :mod:`host.leo`: the LEO job: the antenna simulator, the run pipeline, the plot; model, scenario,
  blocks;
* :mod:`host.vectors`: register traffic for RTL (tone, corners, coverage) and ``ifproc golden``;
  model, scenario, blocks, leo (a LEO golden file records the LEO job's inputs);
* :mod:`host.paper`: the paper's analysis and figures; model;
* :mod:`host.sweep`: the bit-width and update-rate sweep; model, scenario, leo.

No import circle anywhere in ifproc/ or host/.  ifproc/ imports host only from
ifproc/host_commands.py, inside its functions.  docs/host.md documents the methods.
"""
