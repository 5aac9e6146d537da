"""Build the optional C kernel ``activeclass._kernels`` (everything else is in pyproject.toml).

``optional=True``: when the compiler or the Python headers are missing, setuptools warns and the
install goes on without the kernel; :mod:`activeclass.objectives` then uses its numpy path.
The module uses only the Python C API and the buffer protocol, so the build needs no numpy.
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "activeclass._kernels",
            ["src/activeclass/_kernels.c"],
            extra_compile_args=["-O3"],
            optional=True,
        )
    ]
)
