"""Counts the torch ops dispatched while active, by the method of the watched objects they ran in.

On a GPU an env step that is not waiting for the device is paced by the host queueing kernels, one or a few
per op, so the ops per step say where its host time goes (#17); on the CPU device they count the same. Ops
are counted at the dispatch level (a composite such as ``linear`` as the ops it runs), each once for the
innermost watched method it ran in (``exclusive``) and once for every watched method on the call stack
(``inclusive``). The methods of each watched object are wrapped while the census is on and restored after.

    with OpCensus(env=env, terrain=env.terrain) as ops:
        env.step(actions)
    for name, n in ops.inclusive.most_common(10): print(n, ops.exclusive[name], name)
"""

from __future__ import annotations

import collections
import functools
import inspect

from torch.utils._python_dispatch import TorchDispatchMode

OUTSIDE = "(outside the watched methods)"


class OpCensus(TorchDispatchMode):
    """``OpCensus(label=object, ...)``: ops by ``"label.method"``; ``total`` counts every op while active."""

    def __init__(self, **watched):
        super().__init__()
        if not watched:
            raise ValueError("OpCensus needs at least one object to watch, as label=object")
        self.watched = watched
        self.inclusive: collections.Counter = collections.Counter()
        self.exclusive: collections.Counter = collections.Counter()
        self.total = 0
        self._stack: list[str] = []
        self._wrapped: list[tuple[object, str]] = []

    def _wrap(self, label: str, obj: object) -> None:
        for name, _ in inspect.getmembers(type(obj), predicate=inspect.isfunction):
            # dunders, and names the instance itself holds (its own attributes shadow the class's methods)
            if name.startswith("__") or name in getattr(obj, "__dict__", {}):
                continue
            method = getattr(obj, name)
            if not inspect.ismethod(method):  # a staticmethod: no instance to count it for
                continue
            key = f"{label}.{name}"

            @functools.wraps(method)
            def counted(*args, _method=method, _key=key, **kwargs):
                self._stack.append(_key)
                try:
                    return _method(*args, **kwargs)
                finally:
                    self._stack.pop()

            try:
                setattr(obj, name, counted)
            except (AttributeError, TypeError):  # slots, frozen dataclasses: left unwatched
                continue
            self._wrapped.append((obj, name))

    def __enter__(self):
        for label, obj in self.watched.items():
            self._wrap(label, obj)
        return super().__enter__()

    def __exit__(self, *exc):
        try:
            return super().__exit__(*exc)
        finally:
            for obj, name in self._wrapped:
                delattr(obj, name)  # the class's method shows through again
            self._wrapped.clear()

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        self.total += 1
        self.exclusive[self._stack[-1] if self._stack else OUTSIDE] += 1
        for key in set(self._stack):  # a recursive method counts an op once
            self.inclusive[key] += 1
        return func(*args, **(kwargs or {}))

    def table(self, top: int = 20) -> list[dict]:
        """The ``top`` methods by inclusive ops: name, inclusive, exclusive."""
        rows = self.inclusive.most_common(top)
        return [{"method": k, "inclusive": n, "exclusive": self.exclusive[k]} for k, n in rows]
