"""Initializes warp once, quietly (warnings only), and without its "Could not find or load the NVIDIA CUDA
driver" line on machines that have no NVIDIA driver (where the CPU device is expected); anything else warp
prints is kept."""

from __future__ import annotations

import os
import sys
import tempfile

NO_DRIVER_LINE = "Could not find or load the NVIDIA CUDA driver"


def init_warp() -> None:
    """wp.init() (idempotent); called once when legged_ladder is imported."""
    import logging

    import warp as wp

    wp.config.log_level = logging.WARNING  # warp logs its banner and a line per kernel module otherwise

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
