"""Strict configuration models and YAML loading with line numbers in errors.

Every component has one pydantic model deriving from :class:`StrictModel` (unknown keys are
errors, as in Cartographer's "every key must be read"). YAML files are loaded through
:func:`load_yaml_model`, which reports the file, the key path and the line of the first
problem in one line.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from tofslam.errors import ConfigError, TofslamError

M = TypeVar("M", bound=BaseModel)


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are rejected, values validated on assignment."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


def _line_index(node: yaml.Node, path: tuple = ()) -> dict[tuple, int]:
    """Map every key path in a composed YAML tree to its 1-based line number."""
    lines: dict[tuple, int] = {path: node.start_mark.line + 1}
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            key = key_node.value
            lines[path + (key,)] = key_node.start_mark.line + 1
            sub = _line_index(value_node, path + (key,))
            sub.pop(path + (key,), None)
            lines.update(sub)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines.update(_line_index(item, path + (i,)))
    return lines


def read_yaml(path: Path) -> tuple[Any, dict[tuple, int]]:
    """Read a YAML file; return the data and a key-path -> line map.

    Raises:
        ConfigError: file missing or not valid YAML (with the line of the syntax error).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not UTF-8 text, expected a YAML file") from None
    return parse_yaml_text(text, str(path))


def parse_yaml_text(text: str, source: str) -> tuple[Any, dict[tuple, int]]:
    """Parse YAML text; ``source`` names it in errors."""
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}" if mark is not None else "unknown line"
        raise ConfigError(f"{source}: malformed YAML at {where}: {exc.problem}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{source}: malformed YAML: {exc}") from None
    lines = _line_index(node) if node is not None else {}
    return data, lines


def line_suffix(lines: dict[tuple, int] | None, loc: tuple) -> str:
    """`` (line N)`` for the deepest known prefix of the key path ``loc``, or ``""``."""
    if not lines:
        return ""
    probe = tuple(loc)
    while probe and probe not in lines:
        probe = probe[:-1]
    line = lines.get(probe)
    return f" (line {line})" if line is not None else ""


def format_validation_error(exc: ValidationError, source: str, lines: dict[tuple, int] | None = None) -> str:
    """One line naming the first invalid key, its line (if known) and what was expected."""
    err = exc.errors()[0]
    loc = tuple(err["loc"])
    key = ".".join(str(p) for p in loc) or "(top level)"
    where = line_suffix(lines, loc)
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    elif err["type"] == "missing":
        msg = "required key missing"
    extra = len(exc.errors()) - 1
    more = f" [+{extra} more problem{'s' if extra > 1 else ''}]" if extra else ""
    return f"{source}: key '{key}'{where}: {msg}{more}"


def validate_model(model: type[M], data: Any, source: str, lines: dict[tuple, int] | None = None) -> M:
    """Validate ``data`` against ``model``; raise a one-line ConfigError naming the key."""
    if data is None:
        data = {}
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, source, lines)) from None


def load_yaml_model(model: type[M], path: Path) -> M:
    """Load a YAML file into a strict model.

    Raises:
        ConfigError: unreadable file, malformed YAML, unknown or invalid key (with line).
    """
    data, lines = read_yaml(Path(path))
    return validate_model(model, data, str(path), lines)


def model_to_yaml(model: BaseModel) -> str:
    """Serialize a model to YAML (JSON-compatible values, key order kept)."""
    return yaml.safe_dump(model.model_dump(mode="json"), sort_keys=False)


def deep_merge(base: dict, over: dict) -> dict:
    """A new dict: ``over``'s keys replace ``base``'s, nested mappings merged key by key."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def atomic_write_text(path: Path, text: str) -> None:
    """Write a UTF-8 text file under a temporary name and rename it into place."""
    from tofslam.io.output import atomic_write_bytes

    atomic_write_bytes(Path(path), text.encode("utf-8"))


__all__ = [
    "StrictModel",
    "TofslamError",
    "atomic_write_text",
    "deep_merge",
    "format_validation_error",
    "load_yaml_model",
    "model_to_yaml",
    "parse_yaml_text",
    "read_yaml",
    "validate_model",
]
