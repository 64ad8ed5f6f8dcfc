"""The package's one numba decorator: :func:`njit` is ``numba.njit`` with the on-disk cache
and numpy's error model (a float division by zero gives inf or nan, no ``ZeroDivisionError``
check) on every compiled function.

The error model is a flag of each compiled function, and a function compiled for a caller
inherits the caller's flag unless its own decorator sets one; numba's cache keys a compiled
function by its argument types only. One flag for all therefore makes a function the same
machine code whether a test calls it from Python or the 2 kHz loop compiles it in, and in
whichever order they come. It is the flag numba's own parallel loops use; without it the
task loop runs ≈ 12 % slower (docs/performance.md, levers).
"""

from __future__ import annotations

from functools import partial

import numba

njit = partial(numba.njit, cache=True, error_model="numpy")
