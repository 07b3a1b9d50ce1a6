"""Suite-wide test settings.

BLAS threads: the CI machine (and a developer's) has 2 cores; OpenBLAS's
default thread pool oversubscribes them when pytest runs the many small
matrix products of the identification and monitoring code, which made the
identification tests about 7x slower.  The variables must be set before numpy
is first imported, which is why this happens here, at conftest import time
(pytest loads this file before it collects any test module).  An explicit
setting in the environment wins.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
