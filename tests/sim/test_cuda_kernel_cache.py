"""The CUDA kernel cache built on the CPU: the cubins of the module variants a GPU would load."""

import tarfile

import numpy as np
import warp as wp

from legged_ladder.utils.cuda_kernel_cache import CUDA_DEFAULT_BLOCK_DIM, compile_for_cuda, write_archive
from legged_ladder.utils.warp_init import init_warp


def test_cpu_launches_compile_the_cubins_of_their_gpu_variants(tmp_path):
    init_warp()
    from warp._src import context as ctx

    @wp.kernel(module="unique")
    def double(a: wp.array(dtype=float)):
        i = wp.tid()
        a[i] = 2.0 * a[i]

    @wp.kernel(module="unique")
    def add_lane_zero(a: wp.array(dtype=float)):
        i, lane = wp.tid()
        if lane == 0:
            a[i] = a[i] + 1.0

    original_load = ctx.Module.load
    a = wp.array(np.arange(4, dtype=np.float32), device="cpu")
    with compile_for_cuda(arch=90, cache_dir=tmp_path / "cache") as log:
        wp.launch(double, dim=4, inputs=[a], device="cpu")
        wp.launch_tiled(add_lane_zero, dim=[4], inputs=[a], block_dim=64, device="cpu")
        wp.launch(double, dim=4, inputs=[a], device="cpu")  # loaded already: no second entry
    assert ctx.Module.load is original_load and wp.launch_tiled is ctx.launch_tiled  # hooks removed
    np.testing.assert_allclose(a.numpy(), 2.0 * (2.0 * np.arange(4) + 1.0))  # the CPU still ran the kernels

    # The GPU's variants: warp's default block size for a plain launch, the requested one for a tiled launch
    # (the CPU runs both with 1), named as warp names them in its cache.
    expected = [
        double.module.get_module_identifier(CUDA_DEFAULT_BLOCK_DIM),
        add_lane_zero.module.get_module_identifier(64),
    ]
    assert [d.name for d in log.module_dirs] == expected
    assert expected[1] != add_lane_zero.module.get_module_identifier(1)
    assert log.compiled == 2 and log.seconds > 0
    for name in expected:
        assert (tmp_path / "cache" / name / f"{name}.sm90.cubin").stat().st_size > 0
        assert (tmp_path / "cache" / name / f"{name}.meta").exists()

    archive = tmp_path / "cache.tgz"
    assert write_archive(log, archive) >= 4
    with tarfile.open(archive) as tar:
        names = tar.getnames()
    for name in expected:
        assert f"cache/{name}/{name}.sm90.cubin" in names
    assert not any(n.endswith(".o") for n in names)
