"""What a number depends on beyond the seed: the machine's floating-point code paths.

The same seed gives the same benchmark on every x86-64 CPU (generation breaks ties by index),
but training and inference go through SIMD kernels that a CPU picks at run time (torch's
AVX2/AVX512 kernels, numpy's SIMD loops), whose sums differ in the last bits and drift apart over
a training run. Cards and results record this fingerprint, so a bit-for-bit comparison is made
only where it can hold: on a machine with the same code paths.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (from ``/proc/cpuinfo`` on Linux), else the machine type."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_description() -> str:
    """One line naming the CPU, core count, Python and numpy (for people; cards and results
    compare ``machine_fingerprint``)."""
    import numpy as np

    return (
        f"{cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}"
    )


def machine_fingerprint() -> dict[str, str]:
    """``{cpu, torch, torch_cpu_capability, numpy, numpy_simd, torch_threads}`` of this
    process."""
    import numpy as np
    import torch

    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features
    names = ("AVX512_SPR", "AVX512_ICL", "AVX512_SKX", "AVX2")
    widest = [name for name in names if features.get(name)]
    return {
        "cpu": cpu_model(),
        "torch": torch.__version__,
        "torch_cpu_capability": str(torch.backends.cpu.get_cpu_capability()),
        "numpy": np.__version__,
        "numpy_simd": widest[0] if widest else "baseline",
        "torch_threads": str(torch.get_num_threads()),
    }


def same_code_paths(a: dict | None, b: dict | None) -> bool:
    """Whether two fingerprints run the same torch build on the same torch kernels with the
    same number of threads (which sets the order of a reduction's sums)."""
    if not a or not b:
        return False
    keys = ("torch", "torch_cpu_capability", "torch_threads")
    return all(a.get(k) == b.get(k) for k in keys)
