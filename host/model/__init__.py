"""The array and sky model: antenna positions, the source and the LEO, delays, weights, register streams.

NumPy and the standard library only; every other host package builds on it.
"""
