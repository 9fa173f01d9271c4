"""Typed dataclass configs: load from YAML, override from the CLI, save resolved.

A config is a tree of ``@dataclass`` types with defaults; each field's docstring
(a string literal under it) documents it. :func:`from_dict` builds the tree
from a nested mapping and rejects unknown keys with the list of valid ones;
:func:`to_dict` gives the resolved tree back for saving next to a run's outputs.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from transgrasp.core.errors import InputError

__all__ = ["apply_overrides", "deep_merge", "from_dict", "load_layered", "load_yaml", "save_yaml", "to_dict"]

C = TypeVar("C")


def to_dict(cfg: Any) -> dict[str, Any]:
    """Resolved config as plain Python (tuples become lists)."""
    if not dataclasses.is_dataclass(cfg) or isinstance(cfg, type):
        raise InputError(f"expected a dataclass instance, got {type(cfg).__name__}")

    def conv(v: Any) -> Any:
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        if isinstance(v, Path):
            return str(v)
        return v

    return conv(cfg)  # type: ignore[no-any-return]


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise InputError(f"config {where}: expected a mapping for {tp.__name__}, got {type(value).__name__}")
        return from_dict(tp, value, _where=where)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(arg, value, where)
            except InputError as exc:
                errors.append(str(exc))
        raise InputError(f"config {where}: {value!r} fits none of {args}")
    if origin is typing.Literal:
        allowed = typing.get_args(tp)
        if value not in allowed:
            raise InputError(f"config {where}: {value!r} is not one of {list(allowed)}")
        return value
    if origin in (tuple, list):
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise InputError(f"config {where}: expected a list, got {value!r}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise InputError(f"config {where}: expected {len(args)} entries, got {len(value)}")
            return tuple(_coerce(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        inner = args[0] if args else Any
        seq = [_coerce(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(seq) if origin is tuple else seq
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"config {where}: expected a number, got {value!r}")
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            raise InputError(f"config {where}: expected a finite number, got {value!r}")
        return number
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"config {where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise InputError(f"config {where}: expected true/false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise InputError(f"config {where}: expected a string, got {value!r}")
        return value
    if tp is Path:
        if not isinstance(value, (str, Path)):
            raise InputError(f"config {where}: expected a path, got {value!r}")
        return Path(value)
    return value


def from_dict(cls: type[C], data: dict[str, Any], _where: str = "") -> C:
    """Build dataclass ``cls`` from a nested mapping, checking keys and types."""
    if not (dataclasses.is_dataclass(cls) and isinstance(cls, type)):
        raise InputError(f"{cls} is not a dataclass type")
    if not isinstance(data, dict):
        raise InputError(f"config {_where or cls.__name__}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(str(k) for k in set(data) - set(fields))
    if unknown:
        raise InputError(f"config {_where or cls.__name__}: unknown key(s) {unknown}; valid keys are {sorted(fields)}")
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _coerce(hints[name], value, f"{_where + '.' if _where else ''}{name}")
    return cls(**kwargs)


def read_yaml_mapping(path: str | Path) -> dict[str, Any]:
    """A YAML file's top-level mapping (empty file = ``{}``), with errors that name the file."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise InputError(f"config file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        reason = " ".join(str(exc).split())
        raise InputError(f"{path}: invalid YAML ({reason}); fix the file or start from one in configs/") from exc
    if not isinstance(data, dict):
        raise InputError(f"{path}: a config file must be a YAML mapping")
    return data


def load_yaml(cls: type[C], path: str | Path) -> C:
    path = Path(path)
    return from_dict(cls, read_yaml_mapping(path), _where=path.name)


def deep_merge(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``update`` merged in: nested mappings merge key by key, anything else is replaced."""
    out = dict(base)
    for k, v in update.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_layered(cls: type[C], paths: typing.Sequence[str | Path], overrides: typing.Sequence[str] = ()) -> C:
    """Defaults of ``cls``, then each YAML file deep-merged in order (later files win), then ``a.b=value`` overrides.

    This is how a run layers a small recipe (e.g. a fine-tuning stage or an ablation variant) over a preset.
    """
    data: dict[str, Any] = to_dict(cls())
    for path in paths:
        data = deep_merge(data, read_yaml_mapping(Path(path)))
    where = " + ".join(Path(p).name for p in paths) or cls.__name__
    return apply_overrides(from_dict(cls, data, _where=where), list(overrides))


def save_yaml(cfg: Any, path: str | Path) -> None:
    import yaml

    from transgrasp.core.io import atomic_write_text

    atomic_write_text(path, yaml.safe_dump(to_dict(cfg), sort_keys=False))


def apply_overrides(cfg: C, overrides: list[str]) -> C:
    """Apply ``a.b.c=value`` overrides (values parsed as YAML scalars) to a config."""
    import yaml

    data = to_dict(cfg)
    for item in overrides:
        if not isinstance(item, str) or "=" not in item:
            raise InputError(f"override {item!r} must look like key.sub=value")
        key, raw = item.split("=", 1)
        node = data
        parts = key.strip().split(".")
        for p in parts[:-1]:
            if not isinstance(node, dict) or p not in node:
                raise InputError(f"override {item!r}: no config section {p!r}")
            node = node[p]
        if not isinstance(node, dict):
            raise InputError(f"override {item!r}: {'.'.join(parts[:-1])} is a value, not a config section")
        if parts[-1] not in node:
            raise InputError(f"override {item!r}: no key {parts[-1]!r}; valid: {sorted(node)}")
        try:
            node[parts[-1]] = yaml.safe_load(raw)
        except yaml.YAMLError as exc:
            raise InputError(
                f"override {item!r}: the value is not valid YAML ({' '.join(str(exc).split())}); quote strings, "
                "write lists as [1, 2]"
            ) from exc
    return from_dict(type(cfg), data)
