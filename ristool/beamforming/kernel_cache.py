"""`python -m ristool.beamforming.kernel_cache [PRECISION...]`: compile the compiled kernels (the policy's decision,
`unfolded_compiled`, and manifold's ascent, `manifold_compiled`) into numba's on-disk cache for the channels'
precisions (complex64 and complex128 by default) and one and two RISs, so that a process's first decision loads
them instead of compiling. `make install` runs one process per precision, side by side.

The kernels are imported by name here: warmed as `__main__`, their named seams would be other classes than the
ones a solve passes, and the cache would miss."""

from __future__ import annotations

import sys

import numpy as np

from ristool.beamforming import manifold_compiled, unfolded_compiled

PRECISIONS = {"complex64": np.complex64, "complex128": np.complex128}


def main(names: list[str]) -> None:
    unknown = sorted(set(names) - set(PRECISIONS))
    if unknown:
        raise SystemExit(f"kernel_cache: unknown precision {', '.join(unknown)}; expected {', '.join(PRECISIONS)}")
    dtypes = tuple(PRECISIONS[n] for n in names or PRECISIONS)
    print("policy compiled:", "; ".join(unfolded_compiled.warm_cache(dtypes)), flush=True)
    print("manifold compiled:", "; ".join(manifold_compiled.warm_cache(dtypes)), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
