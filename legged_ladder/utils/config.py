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
            if key not in node:  # (obs_groups: a misspelt group role would be ignored by rsl-rl)
                raise KeyError(f"unknown config key {path!r}: {where} has no {key!r} (has {sorted(node)})")
            if last:
                node[key] = value
            else:
                node = node[key]
        elif dataclasses.is_dataclass(node):
            fields = {f.name: f for f in dataclasses.fields(node)}
            if key not in fields:
                raise KeyError(f"unknown config key {path!r}: {where} has no {key!r} (has {list(fields)})")
            if last:
                setattr(node, key, _checked(path, getattr(node, key), value, str(fields[key].type)))
            else:
                node = getattr(node, key)
        else:
            raise KeyError(f"unknown config key {path!r}: {where} is a value, not a section")


UNIT_SUFFIXES = ("_m", "_rad", "_deg", "_n", "_nm", "_kg", "_s", "_m_s", "_rad_s", "_cm")


def revalidate(cfg: Any) -> None:
    """Runs the ``__post_init__`` checks of every dataclass in ``cfg`` again (after overrides changed it)."""
    if dataclasses.is_dataclass(cfg):
        for f in dataclasses.fields(cfg):
            revalidate(getattr(cfg, f.name))
        if hasattr(cfg, "__post_init__"):
            cfg.__post_init__()


def _checked(path: str, old: Any, value: Any, annotation: str = "") -> Any:
    """``value`` for a field whose default is ``old`` (declared ``annotation``), converted where that is lossless
    (int -> float, list -> tuple); a value of another type, or a tuple of another length, is an error naming
    the key. An optional number (default None, declared ``float | None`` or ``int | None``) takes a number or None."""

    def fail(what: str):
        raise ValueError(f"config override {path}={value!r}: {what}")

    if old is None:
        number = annotation.replace(" ", "") in ("float|None", "int|None")
        if not number or value is None:
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail("expected a number or None")
        return float(value) if annotation.startswith("float") else value
    if isinstance(old, dict):
        return value  # free-form fields (e.g. obs_groups)
    if isinstance(old, bool):
        if not isinstance(value, bool):
            fail("expected True or False")
        return value
    if isinstance(old, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail("expected a number")
        return float(value)
    if isinstance(old, int):
        if isinstance(value, bool) or not isinstance(value, int):
            fail("expected an integer")
        return value
    if isinstance(old, str):
        if not isinstance(value, str):
            fail("expected a string")
        return value
    if isinstance(old, (tuple, list)):
        if not isinstance(value, (tuple, list)):
            fail(f"expected a sequence like {tuple(old)!r}")
        unit = path.rsplit(".", 1)[-1].endswith(UNIT_SUFFIXES)  # a physical tuple: (lo, hi), (x, y, z), ...
        if isinstance(old, tuple) and (len(old) == 2 or unit) and len(value) != len(old):
            fail(f"expected {len(old)} values like {tuple(old)!r}")
        if old and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in old):
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                fail("expected numbers")
            value = [float(v) if isinstance(old[0], float) else v for v in value]
        return type(old)(value)
    return value


# keys whose value must be positive (path: what it is)
POSITIVE_KEYS = {
    "env.num_envs": "worlds",
    "env.episode_length_s": "episode length",
    "env.end_after_goal_s": "time after the goal (None: full episodes)",
    "control.decimation": "substeps",
    "commands.goal_radius_m": "goal radius",
    "height_scan_resolution_m": "height scan resolution",
    "flat_max_sole_height_m": "sole tolerance of the flat-terrain flag",
    "max_iterations": "iterations",
    "num_steps_per_env": "steps per env",
    "save_interval": "save interval",
    "algorithm.num_learning_epochs": "epochs",
    "algorithm.num_mini_batches": "mini-batches",
    "algorithm.learning_rate": "learning rate",
}


def check_positive(cfg: Any, keys=POSITIVE_KEYS) -> None:
    """Raises for a present key of ``keys`` whose value is not positive, naming it."""
    for path, what in keys.items():
        node = cfg
        for part in path.split("."):
            node = getattr(node, part, None)
            if node is None:
                break
        if node is not None and not node > 0:
            raise ValueError(f"config {path}={node!r}: the {what} must be positive")


def check_shares(cfg: Any, where: str = "") -> None:
    """Raises for a probability or share field (``prob``, ``*_prob``, ``ladder_fraction``, ``flat_fraction``) of
    the dataclass tree ``cfg`` outside [0, 1], naming it."""
    if not dataclasses.is_dataclass(cfg):
        return
    for f in dataclasses.fields(cfg):
        value, path = getattr(cfg, f.name), f"{where}{f.name}"
        share = f.name == "prob" or f.name.endswith("_prob") or f.name in ("ladder_fraction", "flat_fraction")
        if share and isinstance(value, (int, float)) and not 0.0 <= value <= 1.0:
            raise ValueError(f"config {path}={value!r}: a probability or share must lie in [0, 1]")
        check_shares(value, f"{path}.")


def apply_overrides(cfg: Any, overrides: list[str]) -> None:
    """Applies ``["a.b=1", "c=[0.1, 0.2]"]`` to ``cfg`` (values are Python literals or bare strings)."""
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"config override {item!r} must look like section.key=value")
        path, text = item.split("=", 1)
        apply_override(cfg, path.strip(), _parse_value(text.strip()))
    if overrides:
        revalidate(cfg)  # e.g. LadderRanges checks its ranges
