"""Build of the optional compiled tanh kernel; all other metadata is in pyproject.toml.

``eorinfer.signal._tanh_c`` is a plain CPython extension (C API and buffer protocol only, no
numpy headers). It is ``optional``: without a working C compiler the build prints a warning,
the install still succeeds and :mod:`eorinfer.signal.tanh` uses its numpy kernel.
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

setup(
    ext_modules=[
        Extension(
            "eorinfer.signal._tanh_c",
            sources=["eorinfer/signal/_tanh_c.c"],
            extra_compile_args=_CFLAGS,
            libraries=_LIBS,
            optional=True,
        )
    ]
)
