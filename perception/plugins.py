"""What every plugin registry shares: classes named in a table as ``"module:Class"``, imported only when
chosen (so picking ``thermal_blob`` never loads onnxruntime), and config keys checked by name."""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Iterable
from typing import Any


def plugin_class(table: dict[str, str], name: str, kind: str, error: type[Exception]) -> type:
    """The class registered as ``name`` in ``table``; ``error`` listing the known names otherwise."""
    if name not in table:
        raise error(f"unknown {kind} {name!r}; known {kind}s: {', '.join(sorted(table))}")
    module_name, _, attr = table[name].partition(":")
    return getattr(importlib.import_module(module_name), attr)


def refuse_unknown_keys(kind: str, name: str, config: dict[str, Any], accepted: Iterable[str],
                        error: type[Exception]) -> None:
    accepted = list(accepted)
    unknown = sorted(set(config) - set(accepted))
    if unknown:
        raise error(f"{kind} {name!r}: unknown config key(s) {', '.join(unknown)}; accepted: {', '.join(accepted)}")


def signature_options(cls: type) -> dict[str, Any]:
    """Config keys a plugin class takes as keyword arguments, with their defaults (``inspect.Parameter.empty``
    when required)."""
    params = inspect.signature(cls).parameters
    return {k: p.default for k, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def build_plugin(cls: type, kind: str, name: str, config: dict[str, Any], error: type[Exception]) -> Any:
    """``cls(**config)`` after refusing unknown and missing keys by name."""
    options = signature_options(cls)
    refuse_unknown_keys(kind, name, config, options, error)
    missing = [k for k, d in options.items() if d is inspect.Parameter.empty and k not in config]
    if missing:
        raise error(f"{kind} {name!r}: missing required config key(s) {', '.join(missing)}")
    return cls(**config)
