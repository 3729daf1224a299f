"""Differences between two nested JSON-like dicts, as readable ``key.sub: A there, B requested`` lines."""

from __future__ import annotations

from typing import Any


def flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    """{"a": {"b": 1}} -> {"a.b": 1}; lists and scalars are leaves."""
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        out.update(flatten(v, key) if isinstance(v, dict) and v else {key: v})
    return out


def dict_diff(have: dict, want: dict, have_name: str = "there", want_name: str = "requested") -> list[str]:
    """One line per key whose value differs (or exists on one side only), sorted by key."""
    a, b = flatten(have), flatten(want)
    lines = []
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key, "<absent>"), b.get(key, "<absent>")
        if _norm(va) != _norm(vb):
            lines.append(f"{key}: {va!r} {have_name}, {vb!r} {want_name}")
    return lines


def _norm(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return [_norm(x) for x in v]
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, (int, float)):
        return float(v)
    return v
