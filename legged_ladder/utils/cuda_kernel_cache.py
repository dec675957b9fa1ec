"""Builds the CUDA kernel cache of a task on a machine without a GPU.

A fresh GPU machine spends minutes compiling warp kernels before the first training step (5.5 of the 6 minutes
to the first iteration of ``ladder_teacher`` on an H200). Warp names each compiled module by a hash of its
kernels and options, not of the device, and its bundled NVRTC compiles CUDA code on any machine. So this tool
runs one training iteration of the task on the CPU and, each time a warp module loads there, compiles the same
module variant (the block size a CUDA launch would use) to a cubin for the GPU's architecture. The result, a
.tgz of ``<warp version>/<module>/`` folders laid out as warp's kernel cache, unpacks into ``~/.cache/warp`` of
the GPU machine (``scripts/train_chunk.sh`` does that with ``KERNELS=...``):

    python -m legged_ladder.utils.cuda_kernel_cache --task ladder_teacher --arch 90 --out warp_cache.tgz
    python -m legged_ladder.utils.cuda_kernel_cache --task ladder_teacher ladder_starts.open_prob=0.3

Entry points compile CUDA modules to cubins (``entry_point_warp_settings``), so the GPU looks for exactly these
files. The few modules whose kernels mujoco_warp builds differently on a GPU (its CPU fallbacks) still compile
there; ``--arch`` must be the GPU's compute capability (90: H100 and H200).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tarfile
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from unittest import mock

if __package__ in (None, ""):  # run as a file path: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

CUDA_DEFAULT_BLOCK_DIM = 256  # what warp launches a kernel with on a GPU when the launch names no block_dim


@dataclass
class CudaCompileLog:
    """The module variants compiled for CUDA while ``compile_for_cuda`` was active."""

    arch: int
    module_dirs: list[Path] = field(default_factory=list)
    compiled: int = 0  # variants compiled now (the rest were in the cache already)
    seconds: float = 0.0


@contextlib.contextmanager
def compile_for_cuda(arch: int = 90, cache_dir: str | os.PathLike | None = None):
    """While active, every warp module variant loaded on the CPU is also compiled to an sm_<arch> cubin in
    ``cache_dir`` (default: warp's kernel cache), with the block size the same launch gets on a GPU: its
    ``block_dim``, else warp's CUDA default of 256 (a CPU launch runs with 1)."""
    import warp as wp
    from warp._src import context as ctx

    from legged_ladder.utils.warp_init import init_warp

    init_warp()  # warp's kernel cache folder is known after wp.init()
    log = CudaCompileLog(arch=arch)
    root = Path(cache_dir if cache_dir is not None else wp.config.kernel_cache_dir)
    state = {"block_dim": None, "tiled": False}
    seen = set()
    resolve, launch_tiled, load = ctx._resolve_launch_block_dim, ctx.launch_tiled, ctx.Module.load

    def resolve_hook(device, block_dim):
        if device.is_cpu and not state["tiled"]:  # launch_tiled resolves once more inside launch: keep its request
            state["block_dim"] = block_dim
        return resolve(device, block_dim)

    def launch_tiled_hook(*args, **kwargs):
        state["block_dim"], state["tiled"] = kwargs.get("block_dim"), True
        try:
            return launch_tiled(*args, **kwargs)
        finally:
            state["tiled"] = False

    def load_hook(module, device, block_dim=None, *args, **kwargs):
        module_exec = load(module, device, block_dim, *args, **kwargs)
        if ctx.runtime.get_device(device).is_cpu:
            requested, state["block_dim"] = state["block_dim"], None
            cuda_block_dim = int(requested) if requested is not None and int(requested) > 0 else CUDA_DEFAULT_BLOCK_DIM
            key = (module.name, module.get_module_hash(cuda_block_dim))
            if key not in seen:
                seen.add(key)
                module_dir = root / module.get_module_identifier(cuda_block_dim)
                start = time.perf_counter()
                compiled = module._compile(
                    None, module_dir, output_arch=arch, use_ptx=False, options=module.resolved_options[cuda_block_dim]
                )
                log.seconds += time.perf_counter() - start
                log.compiled += int(compiled)
                log.module_dirs.append(module_dir)
        return module_exec

    ctx._resolve_launch_block_dim, ctx.launch_tiled, wp.launch_tiled, ctx.Module.load = (
        resolve_hook,
        launch_tiled_hook,
        launch_tiled_hook,
        load_hook,
    )
    try:
        yield log
    finally:
        ctx._resolve_launch_block_dim, ctx.launch_tiled, wp.launch_tiled, ctx.Module.load = (
            resolve,
            launch_tiled,
            launch_tiled,
            load,
        )


def write_archive(log: CudaCompileLog, out: str | os.PathLike) -> int:
    """Packs the cubins and metadata of the logged module variants as ``<warp version>/<module>/...`` (the
    layout under ``~/.cache/warp``); returns the number of files."""
    suffixes = (f".sm{log.arch}.cubin", ".meta", ".cu")
    count = 0
    with tarfile.open(out, "w:gz") as tar:
        for module_dir in log.module_dirs:
            for path in sorted(module_dir.iterdir()):
                if path.name.endswith(suffixes):
                    tar.add(path, arcname=f"{module_dir.parent.name}/{module_dir.name}/{path.name}")
                    count += 1
    return count


def main(argv=None) -> CudaCompileLog:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="ladder_teacher", help="registered task whose training kernels to compile")
    p.add_argument("--arch", type=int, default=90, help="the GPU's compute capability (90: H100, H200)")
    p.add_argument("--out", default="warp_cache.tgz", help="the archive to write")
    p.add_argument("--num_envs", type=int, default=16, help="CPU worlds of the one training iteration")
    p.add_argument("overrides", nargs="*", help="train.py config overrides (key=value) of the GPU run")
    args = p.parse_args(argv)
    from legged_ladder import train
    from legged_ladder.utils.warp_init import entry_point_warp_settings

    entry_point_warp_settings()

    with tempfile.TemporaryDirectory() as runs, compile_for_cuda(args.arch) as log:
        with mock.patch.dict(os.environ, {"LEGGED_LADDER_LOG_ROOT": runs}):  # the run's logs go with the folder
            train_args = ["--task", args.task, "--device", "cpu", "--num_envs", str(args.num_envs)]
            train.main(train_args + ["--max_iterations", "1", *args.overrides])
    files = write_archive(log, args.out)
    size_mb = Path(args.out).stat().st_size / 1e6
    print(
        f"{len(log.module_dirs)} module variants for sm_{args.arch} ({log.compiled} compiled now, "
        f"{log.seconds:.0f} s of CUDA compile): {files} files, {size_mb:.1f} MB in {args.out}"
    )
    return log


if __name__ == "__main__":
    main()
