"""Loopback helpers for the transport tests: a free TCP port, a guard against hanging, a pair of zenoh peers."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator

import pytest


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(cond: Callable[[], object], timeout: float = 3.0) -> bool:
    """Whether ``cond()`` came true within ``timeout`` (a guard against hanging, not a timing figure)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.005)
    return bool(cond())


def zenoh_pair_of(lease_s: float = 1.0) -> Iterator[tuple]:
    """Two zenoh transports on loopback, ``a`` listening and ``b`` connecting to it, once each sees the other:
    yields ``(a, b, a's port)`` and closes both after."""
    pytest.importorskip("zenoh")
    from app.transport.zenoh_transport import ZenohTransport

    pa = free_port()
    a = ZenohTransport("a", listen=[f"tcp/127.0.0.1:{pa}"], lease_s=lease_s)
    b = ZenohTransport("b", listen=[f"tcp/127.0.0.1:{free_port()}"], connect=[f"tcp/127.0.0.1:{pa}"],
                       lease_s=lease_s)
    try:
        assert wait_for(lambda: a.peers_alive(0) == {"b"} and b.peers_alive(0) == {"a"})
        yield a, b, pa
    finally:
        b.close()
        a.close()
