"""A worker process of a first run's OpenCL compiles (the command rayonet/__init__.py sets):
compiles the programs it is sent on stdin into the cache folder and answers on stdout."""
from __future__ import annotations

from typing import List

from . import _rayonet


def main(args: List[str]) -> int:
    """args: the device index and the cache folder, as the library appends them."""
    if len(args) != 2:
        return 2
    return _rayonet._serve_build_requests(int(args[0]), args[1])
