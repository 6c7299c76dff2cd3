"""Turn TOML tables into frozen dataclasses, refusing anything the schema does not allow.

A schema is a tree of frozen dataclasses whose fields are declared with :func:`setting`
(a leaf with a default, bounds, allowed values and a line of documentation) or
:func:`section` (a nested table). :func:`build` walks a parsed TOML table against such a
tree; every refusal is a :class:`~common.errors.ConfigError` naming the file, the dotted
key, the offending value and what is allowed, so a user can fix the file from one line.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import stat
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin

from common.errors import ConfigError

T = TypeVar("T")

_MISSING = dataclasses.MISSING


def setting(
    default: Any = _MISSING,
    *,
    doc: str,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    unit: str = "",
    min_len: int | None = None,
    max_len: int | None = None,
) -> Any:
    """Declare a leaf setting: its default, its bounds and one line saying what it is for."""
    meta = {"doc": doc, "ge": ge, "gt": gt, "le": le, "lt": lt, "unit": unit,
            "min_len": min_len, "max_len": max_len}
    if isinstance(default, (list, dict, set)):
        raise TypeError("mutable defaults are not allowed in a frozen schema; use a tuple")
    if default is _MISSING:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def section(cls: type, *, doc: str) -> Any:
    """Declare a nested table, defaulting to the section's own defaults."""
    return dataclasses.field(default_factory=cls, metadata={"doc": doc, "section": True})


def table_list(cls: type, *, doc: str, min_len: int = 0) -> Any:
    """Declare an array of tables (``[[people]]``), each built as ``cls``."""
    return dataclasses.field(default=(), metadata={"doc": doc, "min_len": min_len, "tables": cls})


MAX_FILE_BYTES = 1_000_000  # a configuration or scenario is a few kB; a bigger file is a mistake (and slow to parse)


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning every I/O, size, encoding and syntax problem into a one-line ConfigError.

    Only a regular file of at most :data:`MAX_FILE_BYTES` is read (a directory, a FIFO or ``/dev/zero``
    is refused before opening, a huge file before parsing), and it must be UTF-8 as TOML requires.
    """
    p = Path(path)
    try:
        info = p.stat()
        if stat.S_ISDIR(info.st_mode):
            raise ConfigError(str(path), "", "is a directory, not a TOML file")
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(str(path), "", "is not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise ConfigError(str(path), "", f"is {info.st_size:,} bytes; a config file may have at most "
                                             f"{MAX_FILE_BYTES:,}")
        with p.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError(str(path), "", "file not found") from None
    except IsADirectoryError:
        raise ConfigError(str(path), "", "is a directory, not a TOML file") from None
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot be read ({exc.strerror or exc})") from None
    if len(raw) > MAX_FILE_BYTES:  # it grew while we looked
        raise ConfigError(str(path), "", f"is over {MAX_FILE_BYTES:,} bytes, the most a config file may have")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ConfigError(str(path), "", f"is not UTF-8 text (byte 0x{raw[exc.start]:02X} at line {line}); "
                                         "TOML files must be UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "", f"not valid TOML ({exc})") from None


def load(cls: type[T], path: str | Path, *, overrides: typing.Sequence[str] = ()) -> T:
    """Load ``path`` as an instance of the schema ``cls``, then apply ``key=value`` overrides."""
    data = load_toml(path)
    apply_overrides(data, overrides)
    return with_given(build(cls, data, path=str(path), base_dir=Path(path).resolve().parent), given_keys(data))


def given_keys(data: typing.Mapping[str, Any], prefix: str = "") -> frozenset[str]:
    """The dotted keys of every value a table states (its leaves), e.g. ``{"camera.fps", "base.kind"}``."""
    keys: set[str] = set()
    for key, value in data.items():
        dotted = _join(prefix, key)
        if isinstance(value, dict):
            keys |= given_keys(value, dotted)
        else:
            keys.add(dotted)
    return frozenset(keys)


def with_given(obj: T, given: frozenset[str]) -> T:
    """``obj`` with its ``given`` field (when the schema has one) set to the keys the configuration stated
    (:func:`given_keys`): a setting's default and the same value written out are then told apart."""
    if any(f.name == "given" and not f.init for f in dataclasses.fields(obj)):  # type: ignore[arg-type]
        object.__setattr__(obj, "given", given)  # a derived field of a frozen dataclass
    return obj


def apply_overrides(data: dict[str, Any], overrides: typing.Sequence[str]) -> None:
    """Apply ``section.key=value`` strings (value in TOML syntax, bare words as strings)."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError("--set", item, "expected KEY=VALUE, e.g. base.max_linear=0.5")
        key, raw = (s.strip() for s in item.split("=", 1))
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError("--set", key, f"{part!r} is not a table")
        node[parts[-1]] = value


def build(cls: type[T], data: Any, *, path: str, base_dir: Path | None = None, prefix: str = "",
          defaults: Any = None) -> T:
    """Validate the table ``data`` against the dataclass ``cls`` and construct it.

    Keys absent from ``data`` take their values from ``defaults`` (an instance of ``cls``,
    e.g. a section's default_factory result) when given, else from the field defaults.
    """
    if not isinstance(data, dict):
        raise ConfigError(path, prefix or "(top level)", f"= {_show(data)}: expected a table")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls)
    for key in data:
        if key not in fields:
            where = f"[{prefix}]" if prefix else "the top level"
            close = difflib.get_close_matches(key, fields, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(path, _join(prefix, key),
                              f"unknown key{hint}; allowed in {where}: {', '.join(sorted(fields))}")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        dotted = _join(prefix, name)
        if name not in data:
            if defaults is not None:
                kwargs[name] = getattr(defaults, name)
            elif f.default is _MISSING and f.default_factory is _MISSING:
                raise ConfigError(path, dotted, "required key is missing")
            continue
        section_default = None
        if dataclasses.is_dataclass(hints[name]):
            if defaults is not None:
                section_default = getattr(defaults, name)
            elif f.default_factory is not _MISSING:
                section_default = f.default_factory()
        if section_default is not None:
            kwargs[name] = build(hints[name], data[name], path=path, base_dir=base_dir, prefix=dotted,
                                 defaults=section_default)
        else:
            kwargs[name] = _convert(data[name], hints[name], f.metadata, path=path, key=dotted, base_dir=base_dir)
    try:
        obj = cls(**kwargs)
    except (ValueError, TypeError) as exc:  # cross-field checks in __post_init__
        raise ConfigError(path, prefix or "(top level)", str(exc)) from None
    return obj


def _convert(value: Any, hint: Any, meta: typing.Mapping[str, Any], *, path: str, key: str,
             base_dir: Path | None) -> Any:
    origin = get_origin(hint)
    if meta.get("tables") is not None:
        if not isinstance(value, list):
            raise ConfigError(path, key, f"= {_show(value)}: expected an array of tables ([[{key}]])")
        _check_len(value, meta, path, key)
        return tuple(build(meta["tables"], item, path=path, base_dir=base_dir, prefix=f"{key}[{i}]")
                     for i, item in enumerate(value))
    if dataclasses.is_dataclass(hint):
        return build(hint, value, path=path, base_dir=base_dir, prefix=key)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(hint) if a is not type(None)]
        if len(args) != len(get_args(hint)) and value is None:
            return None
        errors = []
        for arg in args:
            try:
                return _convert(value, arg, meta, path=path, key=key, base_dir=base_dir)
            except ConfigError as exc:
                errors.append(exc.reason)
        raise ConfigError(path, key, " or ".join(errors))
    if origin is Literal:
        allowed = get_args(hint)
        if value not in allowed or type(value) is not type(allowed[0]):
            raise ConfigError(path, key, f"= {_show(value)}: allowed values are {', '.join(map(_show, allowed))}")
        return value
    if origin is tuple:
        args = get_args(hint)
        if not isinstance(value, list):
            raise ConfigError(path, key, f"= {_show(value)}: expected an array")
        if len(args) == 2 and args[1] is Ellipsis:
            _check_len(value, meta, path, key)
            item_types = [args[0]] * len(value)
        else:
            if len(value) != len(args):
                raise ConfigError(path, key, f"= {_show(value)}: expected an array of {len(args)} items")
            item_types = list(args)
        return tuple(_convert(v, t, meta, path=path, key=f"{key}[{i}]", base_dir=base_dir)
                     for i, (v, t) in enumerate(zip(value, item_types)))
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(path, key, f"= {_show(value)}: expected true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, key, f"= {_show(value)}: expected an integer")
        _check_range(value, meta, path, key)
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(path, key, f"= {_show(value)}: expected a number")
        if not math.isfinite(value):
            raise ConfigError(path, key, f"= {_show(value)}: expected a finite number")
        _check_range(value, meta, path, key)
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(path, key, f"= {_show(value)}: expected a string")
        _check_len(value, meta, path, key)
        return value
    if hint is Path:
        if not isinstance(value, str) or not value:
            raise ConfigError(path, key, f"= {_show(value)}: expected a non-empty path string")
        p = Path(value).expanduser()
        if not p.is_absolute() and base_dir is not None:
            p = base_dir / p
        return p
    raise TypeError(f"schema type {hint!r} of {key} is not supported by the config loader")


def _check_range(value: float, meta: typing.Mapping[str, Any], path: str, key: str) -> None:
    ge, gt, le, lt = (meta.get(k) for k in ("ge", "gt", "le", "lt"))
    bounds = []
    ok = True
    if ge is not None:
        bounds.append(f">= {ge}")
        ok &= value >= ge
    if gt is not None:
        bounds.append(f"> {gt}")
        ok &= value > gt
    if le is not None:
        bounds.append(f"<= {le}")
        ok &= value <= le
    if lt is not None:
        bounds.append(f"< {lt}")
        ok &= value < lt
    if not ok:
        raise ConfigError(path, key, f"= {_show(value)}: out of range, allowed {' and '.join(bounds)}")


def _check_len(value: typing.Sized, meta: typing.Mapping[str, Any], path: str, key: str) -> None:
    lo, hi = meta.get("min_len"), meta.get("max_len")
    if lo is not None and len(value) < lo:
        raise ConfigError(path, key, f"= {_show(value)}: needs at least {lo} item(s)/character(s)")
    if hi is not None and len(value) > hi:
        raise ConfigError(path, key, f"= {_show(value)}: allows at most {hi} item(s)/character(s)")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _show(value: Any) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "{table}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def describe(cls: type, *, prefix: str = "", defaults: Any = None) -> list[tuple[str, str, str, str]]:
    """Rows ``(key, default, allowed, doc)`` for every leaf of a schema, for documentation."""
    rows: list[tuple[str, str, str, str]] = []
    hints = typing.get_type_hints(cls)
    if defaults is None:
        try:
            defaults = cls()
        except TypeError:  # a table with required keys has no default instance
            defaults = None
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        key = _join(prefix, f.name)
        hint = hints[f.name]
        if f.metadata.get("section"):
            rows.extend(describe(hint, prefix=key, defaults=getattr(defaults, f.name, None)))
            continue
        if f.metadata.get("tables") is not None:
            rows.append((f"[[{key}]]", "(none)", "array of tables", f.metadata.get("doc", "")))
            rows.extend(describe(f.metadata["tables"], prefix=f"{key}[]"))
            continue
        if defaults is not None:
            default = _doc_value(getattr(defaults, f.name))
        else:
            default = "(required)" if f.default is _MISSING else _doc_value(f.default)
        rows.append((key, default, _allowed(hint, f.metadata), f.metadata.get("doc", "")))
    return rows


def _doc_value(value: Any) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(_doc_value(v) for v in value) + "]"
    if isinstance(value, Path):
        return f'"{value}"'
    return _show(value)


def _allowed(hint: Any, meta: typing.Mapping[str, Any]) -> str:
    origin = get_origin(hint)
    unit = f" {meta['unit']}" if meta.get("unit") else ""
    if origin is Literal:
        return " \\| ".join(_show(a) for a in get_args(hint))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_allowed(a, meta) if a is not type(None) else "none" for a in get_args(hint))
    if origin is tuple:
        return "array"
    bounds = [f"{op} {meta[k]}" for k, op in (("ge", "≥"), ("gt", ">"), ("le", "≤"), ("lt", "<"))
              if meta.get(k) is not None]
    name = {bool: "bool", int: "int", float: "float", str: "string", Path: "path"}.get(hint, str(hint))
    return (name + (" " + ", ".join(bounds) if bounds else "") + unit).strip()
