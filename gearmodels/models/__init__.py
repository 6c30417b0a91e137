"""Model registry: every module in this package that defines ``MODEL`` is a model."""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache

from gearmodels.models.base import Model


@cache
def available_models() -> dict[str, str]:
    """Model name -> module name, found without compiling any kernel."""
    names = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name != "base":
            names[info.name] = f"{__name__}.{info.name}"
    return names


def get_model(name: str) -> Model:
    """The model called ``name`` (its module is named after it)."""
    modules = available_models()
    if name not in modules:
        raise KeyError(f"unknown model {name!r}: allowed {', '.join(sorted(modules))}")
    return importlib.import_module(modules[name]).MODEL
