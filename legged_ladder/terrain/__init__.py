"""Per-world terrain: each world carries its own sample in batched model fields of a few static geoms."""
