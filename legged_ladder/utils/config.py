"""Dataclass configs: conversion to plain dicts (for rsl-rl and logging) and ``a.b.c=value`` overrides."""

from __future__ import annotations

import ast
import dataclasses
from typing import Any


def to_dict(cfg: Any) -> Any:
    """A dataclass tree as nested dicts/lists of plain values."""
    if dataclasses.is_dataclass(cfg):
        return {f.name: to_dict(getattr(cfg, f.name)) for f in dataclasses.fields(cfg)}
    if isinstance(cfg, dict):
        return {k: to_dict(v) for k, v in cfg.items()}
    if isinstance(cfg, (list, tuple)):
        return [to_dict(v) for v in cfg]
    return cfg


def _parse_value(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text  # a bare string such as a class name


def apply_override(cfg: Any, path: str, value: Any) -> None:
    """Sets ``cfg.<path>`` (dots between dataclass fields or dict keys) to ``value``; unknown keys raise."""
    parts = path.split(".")
    node = cfg
    for i, key in enumerate(parts):
        last = i == len(parts) - 1
        where = ".".join(parts[:i]) or "<root>"
        if isinstance(node, dict):
            if key not in node and not last:
                raise KeyError(f"unknown config key {path!r}: {where} has no {key!r} (has {sorted(node)})")
            if last:
                node[key] = value
            else:
                node = node[key]
        elif dataclasses.is_dataclass(node):
            names = [f.name for f in dataclasses.fields(node)]
            if key not in names:
                raise KeyError(f"unknown config key {path!r}: {where} has no {key!r} (has {names})")
            if last:
                old = getattr(node, key)
                if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
                    value = float(value)
                if isinstance(old, tuple) and isinstance(value, list):
                    value = tuple(value)
                setattr(node, key, value)
            else:
                node = getattr(node, key)
        else:
            raise KeyError(f"unknown config key {path!r}: {where} is a value, not a section")


def apply_overrides(cfg: Any, overrides: list[str]) -> None:
    """Applies ``["a.b=1", "c=[0.1, 0.2]"]`` to ``cfg`` (values are Python literals or bare strings)."""
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"config override {item!r} must look like section.key=value")
        path, text = item.split("=", 1)
        apply_override(cfg, path.strip(), _parse_value(text.strip()))
