"""The compiled part of the toolkit: the native flat explorer, ``semantics._explore_native``.

``pyproject.toml`` holds every piece of metadata; this file only declares the C extension
(setuptools reads both). The extension is optional: where no C compiler or no Python headers
are found the install still succeeds and :func:`semantics.explore.explore` runs its
pure-Python engine, which gives the identical LTS (``docs/explorer.md``).
"""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "semantics._explore_native",
            sources=[
                "semantics/native/explore.c",
                "semantics/native/explorer.c",
                "semantics/native/module.c",
                "semantics/native/objects.c",
                "semantics/native/layout.c",
                "semantics/native/reactor.c",
                "semantics/native/intern.c",
            ],
            depends=["semantics/native/native.h", "semantics/native/explorer.h"],
            optional=True,
            extra_compile_args=["-O2", "-std=c11"],
        )
    ]
)
