"""Reading an MDF4 recording of the paper's size (run: python benchmarks/bench_read_mdf.py).

Writes three 117,230 x 17 MDF4 files with asammdf: (a) a logger's file, one channel group (a
10 ms master and 16 float64 channels of seeded noise); (b) the same numbers in two groups, 8
channels at 10 ms and 8 at 5 ms (234,460 samples each), resampled by hold to the 10 ms grid;
(c) enginebench's own file (``Dataset.write("own.mf4")``).  Then times
:func:`bench.dataset.read_recording` on each (best and median of several runs, asammdf already
imported) and checks the values against what was written, bit for bit.  The import of asammdf
(it pulls in pandas and sympy) is timed once, in a fresh interpreter, and printed apart: a
command pays it once per process.  Target: under 1 s per read.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench.dataset import Dataset  # noqa: E402
from bench_read_csv import timed_reads  # noqa: E402  (the timing and its line)

N, K = 117_230, 17


def write_files(folder: Path, seed: int = 0) -> tuple[np.ndarray, dict[str, Path]]:
    from asammdf import MDF, Signal

    rng = np.random.default_rng(seed)
    data = rng.standard_normal((N, K)) * 10.0 ** rng.integers(-3, 4, K)
    data[:, 0] = np.arange(N) * 0.01
    names = ["time"] + [f"ch{i}" for i in range(1, K)]
    t = data[:, 0]
    files = {"logger.mf4": folder / "logger.mf4", "two_rates.mf4": folder / "two_rates.mf4",
             "own.mf4": folder / "own.mf4"}
    mdf = MDF(version="4.10")
    mdf.append([Signal(data[:, j], t, name=names[j], unit="V") for j in range(1, K)],
               acq_name="logger")
    mdf.save(files["logger.mf4"], overwrite=True)
    mdf.close()
    fast_t = np.arange(2 * N) * 0.005
    mdf = MDF(version="4.10")
    mdf.append([Signal(data[:, j], t, name=names[j]) for j in range(1, 9)], acq_name="slow")
    fast = []
    for j in range(9, K):
        x = np.empty(2 * N)
        x[0::2], x[1::2] = data[:, j], rng.standard_normal(N)  # between the grid's times
        fast.append(Signal(x, fast_t, name=names[j]))
    mdf.append(fast, acq_name="fast")
    mdf.save(files["two_rates.mf4"], overwrite=True)
    mdf.close()
    Dataset(channels=tuple(names), data=data, metadata={"sample_time": 0.01}
            ).write(files["own.mf4"])
    return data, files


def import_seconds() -> float:
    """Seconds to import asammdf in a fresh interpreter (the best of three)."""
    code = "import time; t = time.perf_counter(); import asammdf; print(time.perf_counter() - t)"
    return min(float(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                    text=True, check=True).stdout) for _ in range(3))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    print(f"import asammdf (fresh interpreter, once per process): {import_seconds() * 1e3:.0f} ms")
    with tempfile.TemporaryDirectory() as tmp:
        data, files = write_files(Path(tmp))
        print(f"read_recording: {N} x {K} MDF4 ({files['logger.mf4'].stat().st_size / 1e6:.1f} "
              "MB as one group)")
        order = [f"ch{i}" for i in range(1, K)]

        def exact(ds: Dataset) -> bool:
            cols = [ds.channels.index(c) for c in order]
            return (np.array_equal(ds.data[:, cols], data[:, 1:])
                    and np.array_equal(ds.column("time"), data[:, 0]))

        for label, path in files.items():
            timed_reads(path, args.repeat, label, exact)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
