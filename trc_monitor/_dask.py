"""Connecting to an existing Dask scheduler, with an error that names the address."""
from __future__ import annotations

from typing import Any

from trc_monitor.errors import InputError


def connect(address: str, *, timeout_s: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` of the scheduler at ``address``."""
    from dask.distributed import Client
    try:
        return Client(address, timeout=f'{timeout_s:g}s')
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError(f'--scheduler {address!r}: cannot connect within {timeout_s:g} s '
                         f'({err})') from err
