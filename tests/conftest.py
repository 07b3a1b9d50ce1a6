"""Suite-wide test settings.

BLAS threads: the CI machine (and a developer's) has 2 cores; OpenBLAS's
default thread pool oversubscribes them when pytest runs the many small
matrix products of the identification and monitoring code, which made the
identification tests about 7x slower.  numpy is already imported when this
file loads (pytest resolves the package warning classes named in
``filterwarnings`` first), so environment variables would come too late;
threadpoolctl limits the running pools instead, for the whole session.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits

_BLAS_LIMIT = threadpool_limits(limits=1)
