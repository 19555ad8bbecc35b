"""Deprecation aliases for moved modules (kept for one release).

``__getattr__ = moved(__name__, "new.module", ...)`` at module level makes every name of the
new modules reachable from the old path, with a DeprecationWarning that names the new home.
The new modules are imported on first access, not when the old module is: the alias must not
make a low layer (``models``, ``trajectory``) import the hybrid package above it.
"""

from __future__ import annotations

import importlib
import warnings
from typing import Callable

__all__ = ["moved"]


def moved(old: str, *targets: str, names: tuple[str, ...] | None = None) -> Callable[[str], object]:
    """A module ``__getattr__`` forwarding ``old``'s names to ``targets`` with a DeprecationWarning.

    Parameters
    ----------
    old : str
        The deprecated module's name (its ``__name__``).
    *targets : str
        Modules searched in order for a requested name.
    names : tuple of str, optional
        Only these names are forwarded (others raise AttributeError); default all.

    Returns
    -------
    callable
        ``__getattr__(name)`` for the deprecated module.
    """

    def __getattr__(name: str) -> object:
        if not name.startswith("__") and (names is None or name in names):
            for target in targets:
                module = importlib.import_module(target)  # on access: the alias points up the layers
                if hasattr(module, name):
                    warnings.warn(f"`{old}.{name}` is deprecated and will be removed in the next release; "
                                  f"import it from `{target}`.", DeprecationWarning, stacklevel=2)
                    return getattr(module, name)
        raise AttributeError(f"module {old!r} has no attribute {name!r}")

    return __getattr__
