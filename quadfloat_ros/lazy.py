# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""A package face whose names are imported from their modules on first use (PEP 562).

A face that imported every module eagerly would pull rclpy, matplotlib or foxglove into
a user who needs one pure function; this keeps ``import quadfloat_ros.model`` as cheap
as the module asked for.  This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import importlib
from typing import Any

__all__ = ['lazy_face']


def lazy_face(
    package: str, exports: Mapping[str, Sequence[str]]
) -> tuple[list[str], Callable[[str], Any], Callable[[], list[str]]]:
    """Return ``__all__``, ``__getattr__`` and ``__dir__`` for a package face.

    :param package: the package's ``__name__``.
    :param exports: ``{module name relative to the package: names it gives the face}``.
    :return: the face's ``__all__`` (in the order given), and the module-level
        ``__getattr__`` and ``__dir__`` that import a name's module when it is first
        asked for (the value is then cached in the package's namespace).
    :raises ValueError: a name given by two modules.
    """
    home: dict[str, str] = {}
    for module, names in exports.items():
        for name in names:
            if name in home:
                raise ValueError(f'{package}: {name!r} exported by both {home[name]} and {module}')
            home[name] = module
    names = list(home)

    def __getattr__(name: str) -> Any:
        module = home.get(name)
        if module is None:
            raise AttributeError(f'module {package!r} has no attribute {name!r}')
        value = getattr(importlib.import_module(f'{package}.{module}'), name)
        setattr(importlib.import_module(package), name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(names) | set(vars(importlib.import_module(package))))

    return names, __getattr__, __dir__
