"""Warp set-up shared by every kernel module and every caller of warp; imported before any kernel is
defined, it initializes warp.

Signed overflow is undefined behaviour in C and clang exploits it, so kernels compile with
-fwrapv even though configuration validation already keeps every intermediate below 2**62.

Warp's own messages are for whoever debugs warp, not for a user of ifproc: its greeting and its
module-load lines (log level INFO), and the line its native library writes to file descriptor 2
during :func:`warp.init` on a machine without the CUDA driver, ``Warp CUDA warning: Could not find
or load the NVIDIA CUDA driver. GPU execution will not be available.`` (no warp setting silences
it).  They appear with ``IFPROC_DEBUG=1`` in the environment (the command line's ``--debug`` sets
it).  Otherwise warp logs warnings only, the driver line is held back, and asking for a CUDA
device says why there is none (:func:`warp_device`).
"""

import os
import sys
import tempfile

import warp as wp

from ..errors import InputError, debug_from_env

DEBUG = debug_from_env()
DRIVER_WARNING = "Warp CUDA warning: Could not find or load the NVIDIA CUDA driver"

if "-fwrapv" not in (wp.config.cpu_compiler_flags or ""):
    wp.config.cpu_compiler_flags = ((wp.config.cpu_compiler_flags or "") + " -fwrapv").strip()
wp.config.log_level = wp.LOG_INFO if DEBUG else wp.LOG_WARNING
if os.environ.get("IFPROC_KERNEL_CACHE"):
    wp.config.kernel_cache_dir = os.environ["IFPROC_KERNEL_CACHE"]


def _init() -> bool:
    """wp.init() with file descriptor 2 caught and passed on, the missing driver's line only with
    DEBUG; whether that line came."""
    try:
        saved = os.dup(2)
    except OSError:  # no standard error: nothing to hold back
        wp.init()
        return False
    with tempfile.TemporaryFile() as caught:
        sys.stderr.flush()
        os.dup2(caught.fileno(), 2)
        try:
            wp.init()
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            caught.seek(0)
            said = caught.read().decode(errors="replace").splitlines(keepends=True)
            sys.stderr.write("".join(ln for ln in said if DEBUG or not ln.startswith(DRIVER_WARNING)))
    return any(ln.startswith(DRIVER_WARNING) for ln in said)


CUDA_DRIVER_MISSING = _init()  # the native library said it could not load the CUDA driver


def warp_device(name: str):
    """The warp device called `name`.

    Parameters
    ----------
    name : str
        'cpu', 'cuda' or 'cuda:N' (whatever :func:`warp.get_device` takes).

    Raises
    ------
    InputError
        Warp has no such device; the message names it and says why (a CUDA device on a machine
        without the driver: that the driver could not be loaded).
    """
    if isinstance(name, str) and name.startswith("cuda") and not wp.is_cuda_available():
        why = "warp could not load the NVIDIA CUDA driver" if CUDA_DRIVER_MISSING else "warp finds no CUDA device"
        raise InputError(f"device: {name!r} is not available ({why})")
    try:
        return wp.get_device(name)
    except Exception as e:  # warp raises RuntimeError/ValueError for unknown devices
        raise InputError(f"device: {name!r} is not available ({e})") from None


@wp.func
def floor_div(a: wp.int64, b: wp.int64) -> wp.int64:
    """Floor division for b > 0, independent of how the compiler rounds `/`."""
    q = a / b
    if q * b > a:
        q = q - wp.int64(1)
    return q
