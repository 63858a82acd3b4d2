"""Transports by name, in the style of the detector/tracker registries: modules are imported only when chosen
(so ``inprocess`` never loads zenoh) and config keys are checked against the constructor's parameters."""

from __future__ import annotations

import inspect
from typing import Any

from app.transport import Transport, TransportError
from perception.plugins import plugin_class, refuse_unknown_keys

DEFAULT_TRANSPORT = "inprocess"

TRANSPORTS: dict[str, str] = {
    "inprocess": "app.transport.inprocess:InProcessTransport",
    "zenoh": "app.transport.zenoh_transport:ZenohTransport",
}


def transport_class(name: str) -> type:
    """The class registered as ``name``; TransportError listing the known names otherwise."""
    return plugin_class(TRANSPORTS, name, "transport", TransportError)


def transport_options(name: str) -> dict[str, Any]:
    """Config keys ``name`` accepts, with their defaults (``inspect.Parameter.empty`` when required)."""
    params = inspect.signature(transport_class(name)).parameters
    return {k: p.default for k, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def create_transport(name: str = DEFAULT_TRANSPORT, **config: Any) -> Transport:
    """Build the transport ``name``; unknown names and unknown or missing keys are refused by name."""
    cls = transport_class(name)
    options = transport_options(name)
    refuse_unknown_keys("transport", name, config, options, TransportError)
    missing = [k for k, d in options.items() if d is inspect.Parameter.empty and k not in config]
    if missing:
        raise TransportError(f"transport {name!r}: missing required config key(s) {', '.join(missing)}")
    return cls(**config)
