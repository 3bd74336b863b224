"""Build of the optional compiled kernels; all other metadata is in pyproject.toml.

``eorinfer.signal._tanh_c`` (the tanh model), ``eorinfer.signal._profiles_c`` (the Gaussian
and flattened-Gaussian models), ``eorinfer.inference._marginal_c`` (the
one-vector fast path of the log-polynomial marginal likelihood) and
``eorinfer.signal.physical._physical_c`` (the physical model's fast integrator and source
terms) are plain CPython extensions (C API and buffer protocol only, no numpy headers). They
are ``optional``: without a working C compiler the build prints a warning, the install still
succeeds and the numpy code is used.
"""

import sys

from setuptools import Extension, setup

if sys.platform == "win32":
    _CFLAGS: list[str] = []
    _LIBS: list[str] = []
else:
    # no fused multiply-add contraction: the kernel must round like the numpy one
    _CFLAGS = ["-O2", "-ffp-contract=off"]
    _LIBS = ["m"]


def _kernel(name: str, extra_args: tuple[str, ...] = ()) -> Extension:
    """An optional kernel ``eorinfer.<name>`` built from ``eorinfer/<name>.c``."""
    return Extension(f"eorinfer.{name}", sources=[f"eorinfer/{name.replace('.', '/')}.c"],
                     include_dirs=["eorinfer/include"],
                     extra_compile_args=_CFLAGS + list(extra_args), libraries=_LIBS,
                     optional=True)


setup(
    ext_modules=[
        _kernel("signal._tanh_c"),
        _kernel("signal._profiles_c"),
        # errno is never read: sqrt becomes one instruction (the same correctly rounded value)
        _kernel("signal.physical._physical_c",
                () if sys.platform == "win32" else ("-fno-math-errno",)),
        _kernel("inference._marginal_c"),
    ]
)
