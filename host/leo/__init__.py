"""The LEO job (`ifproc run` on a LEO scenario): antenna voltages, the bit-exact beams, the figures, the plot."""
