"""Warp set-up shared by every kernel module; imported before any kernel is defined.

Signed overflow is undefined behaviour in C and clang exploits it, so kernels compile with
-fwrapv even though configuration validation already keeps every intermediate below 2**62.
"""

import os

import warp as wp

if "-fwrapv" not in (wp.config.cpu_compiler_flags or ""):
    wp.config.cpu_compiler_flags = ((wp.config.cpu_compiler_flags or "") + " -fwrapv").strip()
wp.config.log_level = wp.LOG_WARNING
if os.environ.get("IFPROC_KERNEL_CACHE"):
    wp.config.kernel_cache_dir = os.environ["IFPROC_KERNEL_CACHE"]


@wp.func
def floor_div(a: wp.int64, b: wp.int64) -> wp.int64:
    """Floor division for b > 0, independent of how the compiler rounds `/`."""
    q = a / b
    if q * b > a:
        q = q - wp.int64(1)
    return q
