"""Initializes warp without its "Could not find or load the NVIDIA CUDA driver" line on machines that have
no NVIDIA driver (where the CPU device is expected); anything else warp prints is kept. The library changes
none of warp's global settings: only the command-line entry points set theirs (``entry_point_warp_settings``)."""

from __future__ import annotations

import os
import sys
import tempfile

NO_DRIVER_LINE = "Could not find or load the NVIDIA CUDA driver"
_initialized = False


def entry_point_warp_settings() -> None:
    """For entry points (train, play, evaluate, benches), called before the first warp call. Warnings only:
    warp logs its banner and a line per compiled kernel module otherwise. CUDA modules compile to cubins
    (native code for the GPU's architecture) unless warp.config.cuda_output says otherwise: warp would pick PTX
    when the driver is newer than its compiler, which the driver compiles again on every fresh machine, and
    a cache built without a GPU (``legged_ladder.utils.cuda_kernel_cache``) holds cubins."""
    import logging

    import warp as wp

    wp.config.log_level = logging.WARNING
    if wp.config.cuda_output is None:
        wp.config.cuda_output = "cubin"


def init_warp() -> None:
    """wp.init() (idempotent); the simulator calls it before its first warp call."""
    import warp as wp

    global _initialized
    if _initialized:
        return
    _initialized = True
    expect_gpu = os.path.exists("/proc/driver/nvidia") or os.environ.get("CUDA_VISIBLE_DEVICES", "") not in ("",)
    if expect_gpu:
        wp.init()
        return
    sys.stderr.flush()
    sys.stdout.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}  # the native library writes to the process's fds
    with tempfile.TemporaryFile(mode="w+b") as capture:
        try:
            for fd in saved:
                os.dup2(capture.fileno(), fd)
            wp.init()
        finally:  # also when init fails: restore the fds and show what warp said
            for fd, copy in saved.items():
                os.dup2(copy, fd)
                os.close(copy)
            capture.seek(0)
            text = capture.read().decode(errors="replace")
            kept = "".join(line for line in text.splitlines(keepends=True) if NO_DRIVER_LINE not in line)
            if kept:
                sys.stderr.write(kept)
