"""The in-tree PEP 517 build backend: setuptools' own, plus the cffi extension.

pyproject.toml names this module (backend-path = ["bindings"]). It is setuptools.build_meta
with two changes, both in the setup() call it makes where setuptools would exec a setup.py:
  - cffi_modules builds protoswarm._native (so `pip install .` and `pip install -e .` both do);
  - build_ext compiles the project's own C (vm/*.c, sim/*.c) with the strict flags of
    ffi_build.STRICT_CFLAGS first, and links those objects into the extension, while the
    wrapper cffi generates is compiled with the compiler's defaults.
Metadata, package data and editable wheels come from pyproject.toml as usual.
"""

from __future__ import annotations

import os
import sys

from setuptools import build_meta as _orig
from setuptools import setup
from setuptools.command.build_ext import build_ext as _build_ext

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ffi_build  # noqa: E402  (beside this file; the backend path is not a package)

CFFI_MODULES = ["bindings/ffi_build.py:ffibuilder"]


class StrictBuildExt(_build_ext):
    def build_extension(self, ext):
        strict = set(ffi_build.strict_sources())
        own = [s for s in ext.sources if s in strict]
        if own:
            objects = self.compiler.compile(own, output_dir=self.build_temp, include_dirs=ext.include_dirs,
                                            extra_postargs=ffi_build.STRICT_CFLAGS, depends=ext.depends)
            ext.sources = [s for s in ext.sources if s not in strict]
            ext.extra_objects = [*(ext.extra_objects or []), *objects]
        super().build_extension(ext)


class _Backend(_orig._BuildMetaBackend):
    def run_setup(self, setup_script: str = "setup.py") -> None:
        # A backend hook runs with the project root as its cwd (PEP 517).
        setup(cffi_modules=CFFI_MODULES, cmdclass={"build_ext": StrictBuildExt})


_BACKEND = _Backend()

get_requires_for_build_wheel = _BACKEND.get_requires_for_build_wheel
get_requires_for_build_sdist = _BACKEND.get_requires_for_build_sdist
get_requires_for_build_editable = _BACKEND.get_requires_for_build_editable
prepare_metadata_for_build_wheel = _BACKEND.prepare_metadata_for_build_wheel
prepare_metadata_for_build_editable = _BACKEND.prepare_metadata_for_build_editable
build_wheel = _BACKEND.build_wheel
build_sdist = _BACKEND.build_sdist
build_editable = _BACKEND.build_editable
