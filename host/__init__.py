"""Host-side software that feeds the IF processor: geometry, delay and coefficient streams, analysis.

Not built yet (issue 3). The package exists so that the distribution layout is fixed from the start.
"""
