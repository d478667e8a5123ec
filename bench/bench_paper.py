"""Wall time of ``fracpd-paper`` end to end (a fresh process each run, imports included).

Run: ``.venv/bin/python bench/bench_paper.py``.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

RUNS = 5


def main() -> None:
    """Print the median and range of the wall times."""
    exe = shutil.which("fracpd-paper", path=str(Path(sys.executable).parent))
    if exe is None:
        sys.exit("fracpd-paper is not installed next to this Python (run make venv)")
    times = []
    for _ in range(RUNS):
        start = time.perf_counter()
        subprocess.run([exe], check=True, stdout=subprocess.DEVNULL)  # noqa: S603 - our own tool
        times.append(time.perf_counter() - start)
    print(
        f"fracpd-paper wall time over {RUNS} runs: median {statistics.median(times):.2f} s "
        f"(min {min(times):.2f}, max {max(times):.2f}); target <= 30 s"
    )


if __name__ == "__main__":
    main()
