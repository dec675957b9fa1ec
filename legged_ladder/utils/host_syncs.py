"""Counts the places where torch code would make the host wait for a CUDA device, on any device.

On CUDA, a host wait (the launch queue drains, the GPU then idles while Python queues the next kernels)
comes from reading a device value on the host: ``.item()``, ``bool(t)`` / ``if t.any():``, ``int(t)``,
``.tolist()``, and from ops whose output size depends on the data: ``nonzero``, boolean-mask
indexing ``x[mask]`` and ``x[mask] = v``, ``masked_select``, ``unique``, ``repeat_interleave`` with tensor
repeats. The other way, a tensor made from Python data on the device (``torch.tensor([...], device=d)``,
``x.new_tensor([...])``, ``torch.as_tensor(list)``, an index given as a Python list, ``x[..., [0, 2]]``) is copied
from the host with a wait for the stream (PyTorch's ``memcpy_and_sync``): counted as "Python data to the device"
where it has a dimension (the tensor is lifted from Python data: ``aten::lift_fresh``). Not counted: a 0-d one,
which on the CPU device is also what storing a Python number (``x[i] = 0.0``) lifts, a store that on CUDA passes
the number to the kernel instead; and warp's ``to_torch`` of a CPU array, a view on CUDA. On the CPU device
these cost nothing, so they go unseen in CPU tests; this dispatch mode names them by call site, so that a test
on CPU can bound the syncs of an env step that runs on a GPU (``.tolist()``, which dispatches no op, is counted
by wrapping it while the mode is on). Not seen: copies to the host (``.cpu()``, ``.numpy()``), which are no
ops on the CPU device.

    with HostSyncCounter() as syncs:
        env.step(actions)
    print(syncs.total, syncs.by_site.most_common(5))
"""

from __future__ import annotations

import collections
import os
import traceback

import torch
from torch.utils._python_dispatch import TorchDispatchMode

_DATA_DEPENDENT = {
    "aten::nonzero",
    "aten::masked_select",
    "aten::_local_scalar_dense",
    "aten::is_nonzero",
    "aten::item",
    "aten::unique_dim",
    "aten::_unique2",
    "aten::_unique",
    "aten::repeat_interleave",
    "aten::bincount",  # on CUDA it reads the input's min and max on the host before counting
}


_THIS_FILE = __file__


def _from_warp() -> bool:
    """Whether warp made the tensor (its to_torch of a CPU array goes through numpy; on CUDA it is a view)."""
    return any(f"{os.sep}warp{os.sep}" in f.filename for f in traceback.extract_stack(limit=8))


def _is_bool_index(indices) -> bool:
    return any(isinstance(i, torch.Tensor) and i.dtype == torch.bool for i in indices or ())


class HostSyncCounter(TorchDispatchMode):
    """Counts host waits by op and by the first call site outside torch (``file:line``)."""

    def __init__(self):
        super().__init__()
        self.by_op: collections.Counter[str] = collections.Counter()
        self.by_site: collections.Counter[str] = collections.Counter()

    @property
    def total(self) -> int:
        return sum(self.by_op.values())

    def _record(self, op: str) -> None:
        self.by_op[op] += 1
        # frames of torch and of this counter are not call sites
        frames = [f for f in traceback.extract_stack() if "torch/" not in f.filename and f.filename != _THIS_FILE]
        f = frames[-1] if frames else None
        self.by_site[f"{f.filename}:{f.lineno}" if f else "?"] += 1

    def __enter__(self):
        out = super().__enter__()
        tolist = torch.Tensor.tolist
        self._saved_tolist = [*getattr(self, "_saved_tolist", []), tolist]  # a stack: nested use restores in order

        def counted_tolist(tensor):
            self._record("Tensor.tolist")
            return tolist(tensor)

        torch.Tensor.tolist = counted_tolist  # process-wide while on: count from one thread at a time
        return out

    def __exit__(self, *exc):
        torch.Tensor.tolist = self._saved_tolist.pop()
        return super().__exit__(*exc)

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        name = func._schema.name
        if name in _DATA_DEPENDENT:
            self._record(name)
        elif name in ("aten::index", "aten::index_put", "aten::index_put_", "aten::_index_put_impl_"):
            if _is_bool_index(args[1]):
                self._record(f"{name} (bool mask)")
        elif name == "aten::lift_fresh" and args[0].dim() >= 1 and not _from_warp():
            self._record("Python data to the device")
        return func(*args, **kwargs)
