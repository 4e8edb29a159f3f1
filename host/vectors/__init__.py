"""Golden vectors for RTL: tone and corner register traffic, its coverage, and `ifproc golden`."""
