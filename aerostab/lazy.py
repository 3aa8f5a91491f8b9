"""Lazy re-exports for package ``__init__`` files (PEP 562): import a submodule on first use.

Why: ``aerostab validate``, ``aerostab list`` and ``--help`` must answer at once, and importing
JAX costs about 1.5-2.5 s. The study schema, the presets and the tables are plain Python and
numpy; only running a study needs JAX. So a package's ``__init__`` names its public objects and
the submodules they live in, and each submodule is imported when one of its names is first read
(``aerostab.simulate`` imports JAX; ``aerostab.spacecraft_values`` does not).
``tests/test_lazy_imports.py`` checks that validating every gallery study imports no JAX.
"""

import importlib
import sys
import types


class _LazyPackage(types.ModuleType):
    """A package whose exported names win over its submodules of the same name.

    Importing ``aerostab.simulate`` (the module) makes Python set the package attribute
    ``simulate`` to that module; the package exports the function ``simulate`` under the same
    name, so the attribute is set to the exported object instead.
    """

    def __setattr__(self, name, value):
        where = self.__dict__.get("_lazy_where", {})
        if name in where and isinstance(value, types.ModuleType) and value.__name__ == f"{self.__name__}.{name}":
            value = getattr(importlib.import_module(where[name]), name)
        super().__setattr__(name, value)


def lazy_exports(namespace: dict, exports: dict[str, tuple[str, ...]]):
    """Return ``(__getattr__, __dir__, __all__)`` for a package whose names live in submodules.

    Args:
        namespace: the package's ``globals()`` (a name read once is stored there).
        exports: submodule path → the names it provides.
    """
    where = {name: module for module, names in exports.items() for name in names}
    package = namespace["__name__"]
    namespace["_lazy_where"] = where
    sys.modules[package].__class__ = _LazyPackage

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted({*namespace, *where})

    return __getattr__, __dir__, list(where)
