"""Host-side software that feeds the IF processor: geometry, sky, delays, weights, register streams.

    from host.geometry import ata42, ata350          # ENU positions and fibre delays
    from host.sky import CelestialSource, PolarLeo   # the source and the LEO
    from host.weights import NullBand, null_weights  # steering plus wideband nulls
    from host.streams import Tracking, register_streams   # the loads ifproc.Emulator consumes
    from host.paper import main                      # the paper's analysis (needs matplotlib)

Uses numpy (ifproc never imports host).  docs/host.md documents the methods.
"""
