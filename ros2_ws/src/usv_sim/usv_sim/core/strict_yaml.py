"""A strict reader for YAML configuration files: one clear error per problem.

`read_yaml` parses with a safe loader that constructs no objects from tags and refuses
duplicate keys.  `Reader` gives typed access to one mapping of the file with its dotted
path, so that every error names the file, the field and the bound; `done()` refuses the
keys nobody read.  Numbers may be YAML numbers or strings such as "pi/2" or "-5*pi/12"
(angles as papers print them).  Nothing here knows what a scenario holds: each package
validates the sections it owns with these checks.
"""
from __future__ import annotations

import difflib
import math
import re
from pathlib import Path
from typing import Any

import yaml


class ScenarioError(ValueError):
    """A scenario file is unreadable or invalid; the message names file, field and bound."""


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys."""


def _construct_mapping(loader, node, deep=False):
    keys = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in keys:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key '{key}'", key_node.start_mark)
        keys.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file safely; any problem becomes a ScenarioError naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read: {exc}") from None
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = str(exc.problem or exc.context)
        if "constructor for the tag" in problem:
            problem += " (YAML tags that construct objects are never loaded)"
        raise ScenarioError(f"{path}: {where}YAML error: {problem}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: YAML error: {exc}") from None
    if data is None:
        raise ScenarioError(f"{path}: the file is empty")
    return data


# --- field checks ---------------------------------------------------------------

_PI_RE = re.compile(r"^\s*([-+]?\s*(?:\d+(?:\.\d*)?|\.\d+)?)\s*\*?\s*pi\s*(?:/\s*(\d+(?:\.\d*)?))?\s*$")


def yaml_text(value: Any) -> str:
    """A value as it is spelled in YAML (true, null, "40"), for messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(yaml_text(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {yaml_text(v)}" for k, v in value.items()) + "}"
    return str(value)


class Reader:
    """Typed access to one mapping of the file, with its dotted path for messages.

    `label` follows the path in every message of this mapping and its children (a
    vessel's name after `vessels[1]`); `expect(keys)` declares the keys this mapping may
    hold, so that a missing one next to a near miss is reported as the typo it is."""

    def __init__(self, source: str, data: Any, path: str, label: str = ""):
        self.source, self.path, self.label = source, path, label
        if not isinstance(data, dict):
            self.fail(path, f"must be a mapping, got {yaml_text(data)}")
        self.data = data
        self.used: set[str] = set()
        self.known: set[str] = set()

    def fail(self, field_path: str, msg: str):
        raise ScenarioError(f"{self.source}: {field_path or '(top level)'}{self.label}: {msg}")

    def expect(self, keys) -> None:
        self.known |= set(keys)

    def _near_miss(self, key: str) -> str | None:
        """A key of the file that is not one of ours and looks like `key`."""
        strangers = [k for k in self.data if isinstance(k, str) and k not in self.used and k not in self.known]
        close = difflib.get_close_matches(key, strangers, n=1, cutoff=0.6)
        return close[0] if close else None

    def here(self, key) -> str:
        return f"{self.path}.{key}" if self.path else str(key)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=...):
        self.used.add(key)
        if key not in self.data:
            if default is ...:
                typo = self._near_miss(key) if self.known else None
                if typo is not None:
                    self.fail(self.here(typo), f"unknown key; did you mean '{key}'?")
                self.fail(self.here(key), "missing (required)")
            return default
        return self.data[key]

    def child(self, key: str, default=...) -> "Reader":
        value = self.raw(key, {} if default is ... else default)
        if value is None:
            value = {}
        return Reader(self.source, value, self.here(key), self.label)

    def number(self, key: str, default=..., lo=None, hi=None, lo_strict=False) -> float:
        return check_number(self.source, self.here(key) + self.label, self.raw(key, default), lo, hi, lo_strict)

    def integer(self, key: str, default=..., lo=None, hi=None) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(self.here(key), f"must be an integer, got {yaml_text(value)}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            self.fail(self.here(key), f"must be in [{lo}, {hi}], got {value}")
        return value

    def boolean(self, key: str, default=...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(self.here(key), f"must be true or false, got {yaml_text(value)}")
        return value

    def string(self, key: str, default=..., choices=None, pattern=None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            self.fail(self.here(key), f"must be a string, got {yaml_text(value)}")
        if choices is not None and value not in choices:
            self.fail(self.here(key), f"must be one of {', '.join(choices)}; got '{value}'")
        if pattern is not None and not pattern.match(value):
            self.fail(self.here(key), f"must match {pattern.pattern}; got '{value}'")
        return value

    def vector(self, key: str, n: int, default=..., lo=None, hi=None, lo_strict=False) -> tuple[float, ...]:
        value = self.raw(key, default)
        where = self.here(key)
        if not isinstance(value, (list, tuple)) or len(value) != n:
            self.fail(where, f"must be a list of {n} numbers, got {yaml_text(value)}")
        return tuple(check_number(self.source, f"{where}[{i}]{self.label}", x, lo, hi, lo_strict)
                     for i, x in enumerate(value))

    def done(self) -> None:
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            known = sorted(self.used | self.known)
            close = difflib.get_close_matches(str(unknown[0]), known, n=1, cutoff=0.6)
            hint = f"did you mean '{close[0]}'? " if close else ""
            self.fail(self.here(unknown[0]), f"unknown key; {hint}(known here: {', '.join(known) or '(none)'})")


def check_number(source: str, where: str, value: Any, lo=None, hi=None, lo_strict=False) -> float:
    """A finite float within bounds, from a YAML number or a 'k*pi/m' string."""
    if isinstance(value, str):
        m = _PI_RE.match(value)
        if not m:
            quoted = " (a string: write the number without quotes)" if _is_number_text(value) else ""
            raise ScenarioError(f"{source}: {where}: must be a number (or like 'pi/2', '-5*pi/12'), "
                                f"got {yaml_text(value)}{quoted}")
        coeff = m.group(1).replace(" ", "")
        num = float(coeff) if coeff not in ("", "+", "-") else (-1.0 if coeff == "-" else 1.0)
        value = num * math.pi / (float(m.group(2)) if m.group(2) else 1.0)
    elif isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{source}: {where}: must be a number, got {yaml_text(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f"{source}: {where}: must be finite, got {value}")
    if lo is not None and (value <= lo if lo_strict else value < lo):
        raise ScenarioError(f"{source}: {where}: must be {'>' if lo_strict else '>='} {lo:g}, got {value:g}")
    if hi is not None and value > hi:
        raise ScenarioError(f"{source}: {where}: must be <= {hi:g}, got {value:g}")
    return value


def _is_number_text(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True

