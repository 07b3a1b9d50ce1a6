"""Reading a plain recording of the paper's size (run: python benchmarks/bench_read_csv.py).

Writes a 117,230 x 17 plain CSV (a ``time`` column at 10 ms and 16 channels of seeded noise,
every float written by ``repr``, 17 significant digits: the worst case for a parser) and a
semicolon / decimal-comma copy, then times :func:`bench.dataset.read_recording` on each (best
and median of several runs) and checks that the values come back bit-identical.  Target: under
1 s for the comma file.  The fast path is one ``np.fromstring`` over the whole body; the
row-by-row parser only runs to locate an error.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.dataset import read_recording  # noqa: E402

N, K = 117_230, 17


def write_files(folder: Path, seed: int = 0) -> tuple[np.ndarray, Path, Path]:
    rng = np.random.default_rng(seed)
    data = rng.standard_normal((N, K)) * 10.0 ** rng.integers(-3, 4, K)
    data[:, 0] = np.arange(N) * 0.01
    names = ["time"] + [f"ch{i}" for i in range(1, K)]
    rows = ["".join(",".join(map(repr, r)) + "\n" for r in data.tolist())]
    comma = folder / "plain.csv"
    comma.write_text(",".join(names) + "\n" + rows[0])
    semi = folder / "semicolon.csv"
    semi.write_text(";".join(names) + "\n" + rows[0].replace(",", ";").replace(".", ","))
    return data, comma, semi


def timed_reads(path: Path, repeat: int, label: str, exact) -> None:
    """Read ``path`` with ``read_recording`` ``repeat`` times and print one line: best and
    median seconds, whether ``exact(ds)`` holds (the values bit for bit), the sample time."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        ds = read_recording(path)
        times.append(time.perf_counter() - t0)
    print(f"  {label:<14} best {min(times) * 1e3:.0f} ms, median "
          f"{statistics.median(times) * 1e3:.0f} ms over {repeat} runs; "
          f"bit-identical: {bool(exact(ds))}; sample time {ds.metadata.get('sample_time')} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data, comma, semi = write_files(Path(tmp))
        print(f"read_recording: {N} x {K} plain CSV ({comma.stat().st_size / 1e6:.1f} MB)")
        for path in (comma, semi):
            timed_reads(path, args.repeat, path.name, lambda ds: np.array_equal(ds.data, data))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
