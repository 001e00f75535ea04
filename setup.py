"""Builds the optional ahead-of-time compiled codec kernels (hwtool/compress/aot.py).

Everything else about the package is in pyproject.toml.  The kernels are compiled
for this machine's CPU (numba's "host" target).  When the build fails
(no C compiler, say), the install still succeeds and the kernels run through
numba's just-in-time compiler instead.
"""

import os
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class BuildKernels(build_ext):
    def build_extension(self, ext):
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        from hwtool.compress import aot
        out = os.path.dirname(self.get_ext_fullpath(ext.name))
        os.makedirs(out, exist_ok=True)
        aot.build(out)


setup(ext_modules=[Extension("hwtool.compress._aot", sources=[], optional=True)],
      cmdclass={"build_ext": BuildKernels})
