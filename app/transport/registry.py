"""Transports by name, in the style of the detector/tracker registries: modules are imported only when chosen
(so ``inprocess`` never loads zenoh) and config keys are checked against the constructor's parameters."""

from __future__ import annotations

from typing import Any

from app.transport import Transport, TransportError
from perception.plugins import build_plugin, plugin_class, signature_options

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
    return signature_options(transport_class(name))


def create_transport(name: str = DEFAULT_TRANSPORT, **config: Any) -> Transport:
    """Build the transport ``name``; unknown names and unknown or missing keys are refused by name."""
    return build_plugin(transport_class(name), "transport", name, config, TransportError)
