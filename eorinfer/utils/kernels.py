"""The optional compiled kernels: load them where built, and choose one per call site.

Each kernel is a plain CPython extension declared ``optional`` in ``setup.py``
(``eorinfer.signal._tanh_c``, ``eorinfer.signal._profiles_c``,
``eorinfer.signal.physical._physical_c``,
``eorinfer.inference._marginal_c``); without a C compiler it is missing and the numpy code
runs. ``EORINFER_PURE_PYTHON=1`` (read at import of the module that asks) makes "numpy" the
default even where a kernel is built.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

from eorinfer.errors import ConfigError

KERNELS = ("c", "numpy")


def optional_extension(name: str) -> ModuleType | None:
    """The compiled extension module ``name``, or None where it was not built."""
    try:
        return importlib.import_module(name)
    except ImportError:  # pragma: no cover - depends on the build
        return None


def pure_python_requested() -> bool:
    """True when the environment sets ``EORINFER_PURE_PYTHON`` to anything but "" or "0"."""
    return os.environ.get("EORINFER_PURE_PYTHON", "") not in ("", "0")


def default_kernel(extension: ModuleType | None) -> str:
    """"c" when ``extension`` is built and pure Python is not requested, else "numpy"."""
    return "c" if extension is not None and not pure_python_requested() else "numpy"


def resolve_kernel(kernel: str | None, default: str, extension: ModuleType | None,
                   field: str, name: str) -> str:
    """Validate a requested kernel.

    Parameters
    ----------
    kernel : {"c", "numpy"} or None
        The request (None: ``default``).
    default : str
        The module's default kernel.
    extension : module or None
        The compiled extension ("c" needs it).
    field : str
        Configuration name for the error message, e.g. ``"signal.kernel"``.
    name : str
        Dotted name of the extension, for the error message.

    Returns
    -------
    str

    Raises
    ------
    ConfigError
        On an unknown kernel, or "c" where the extension is not built.
    """
    chosen = default if kernel is None else kernel
    if chosen not in KERNELS:
        raise ConfigError(field, chosen, "'c' or 'numpy' (or None for the default)")
    if chosen == "c" and extension is None:
        raise ConfigError(field, chosen, f"'numpy': the compiled kernel {name} is not built "
                          "(reinstall with a C compiler)")
    return chosen
