"""Runs pytest as on another processor: ``python -m tests.another_processor [PYTEST ARGS]``.

A result that goes through BLAS, libm or an iterative search differs in its last bits between processors
(their vector units, their fused multiply-add, their BLAS kernels). The suite's tolerances are meant to hold on
every one; this runs it with the code paths of another processor on this one:

- numba compiles the kernels for a generic target of the architecture (``NUMBA_CPU_NAME=generic``: no AVX, no
  FMA; a compile cache of its own);
- OpenBLAS takes its kernels of an older processor (``OPENBLAS_CORETYPE``, x86-64) on one thread;
- glibc's libm takes its variants without AVX and FMA (``GLIBC_TUNABLES``, x86-64): ``sin``, ``cos`` and
  ``exp`` round some arguments differently.
"""

from __future__ import annotations

import os
import platform
import sys

#: The environment of another processor, for every machine and for x86-64 ones.
ANOTHER_PROCESSOR = {"NUMBA_CPU_NAME": "generic", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
X86_64 = {"OPENBLAS_CORETYPE": "Prescott", "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX"}


def environment() -> dict[str, str]:
    """This process's environment with another processor's settings."""
    extra = {**ANOTHER_PROCESSOR, **(X86_64 if platform.machine() in ("x86_64", "AMD64") else {})}
    return {**os.environ, **extra}


if __name__ == "__main__":
    os.execve(sys.executable, [sys.executable, "-m", "pytest", *sys.argv[1:]], environment())
