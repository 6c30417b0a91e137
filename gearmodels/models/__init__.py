"""Model registry: the models of this package (every module here that defines ``MODEL``), those
that installed packages declare under the entry-point group ``gearsweep.models``, and those
registered in this process by :func:`register`.

A model from outside the package is one importable module defining ``MODEL`` (a
:class:`~gearmodels.models.base.Model`), declared by its distribution as an entry point::

    [project.entry-points."gearsweep.models"]
    duffing_one_sided = "my_package.duffing"

or registered by ``register("my_package.duffing")`` before use. A study's plan carries the module
name, so a worker process that has not registered it imports it by name (it must be importable
there: installed, or on the workers' ``PYTHONPATH``).
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache
from importlib.metadata import entry_points

from gearmodels.models.base import Model, ModelError

#: the entry-point group under which a distribution declares its models: ``<model name> = <module>``
ENTRY_POINT_GROUP = "gearsweep.models"

_REGISTERED: dict[str, str] = {}


@cache
def _discovered() -> dict[str, str]:
    # the package's own modules are named after their models; an entry point cannot shadow them
    names = {info.name: f"{__name__}.{info.name}" for info in pkgutil.iter_modules(__path__) if info.name != "base"}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        names.setdefault(point.name, point.value)
    return names


def available_models() -> dict[str, str]:
    """Model name -> module name, found without importing any model or compiling any kernel."""
    return {**_discovered(), **_REGISTERED}


def register(module: str) -> Model:
    """Register the model that the importable module ``module`` defines as ``MODEL`` and return it."""
    model = _load(module)
    _REGISTERED[model.name] = module
    return model


def _load(module: str, name: str | None = None) -> Model:
    model = getattr(importlib.import_module(module), "MODEL", None)
    if not isinstance(model, Model):
        raise ModelError(f"module {module!r} defines no MODEL (a gearmodels.models.base.Model)")
    if name is not None and model.name != name:
        raise ModelError(f"module {module!r} defines model {model.name!r}, not {name!r}")
    return model


def model_module(name: str) -> str:
    """The module that defines the model called ``name``."""
    modules = available_models()
    if name not in modules:
        raise KeyError(f"unknown model {name!r}: allowed {', '.join(sorted(modules))}")
    return modules[name]


def get_model(name: str, module: str | None = None) -> Model:
    """The model called ``name``; ``module``: where to import it from when it is not known here
    (a worker process running a study planned in another process)."""
    if module is not None and name not in available_models():
        return _load(module, name)
    return _load(model_module(name), name)


__all__ = ["ENTRY_POINT_GROUP", "available_models", "get_model", "model_module", "register"]
