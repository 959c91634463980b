"""laservs.run against the binary: the same campaign, the same machine, the same run.

    CARGO_TARGET_DIR=$PWD/target .venv/bin/pip install ./python
    cargo build --release
    .venv/bin/python benches/python.py [CONFIG] [--trials N] [--repeats R]

Runs CONFIG (configs/robustness.toml unless given) at N trials (10^5) through
`target/release/laservs run` and through `laservs.run`, alternately, R times each (3), and
prints each wall time, the medians and their ratio. Both write their report (table, summary,
page, recordings) to a temporary directory; their tables are compared byte for byte.
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import laservs

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    args = argparse.ArgumentParser()
    args.add_argument("config", nargs="?", default=str(ROOT / "configs" / "robustness.toml"))
    args.add_argument("--trials", type=int, default=100_000)
    args.add_argument("--repeats", type=int, default=3)
    args.add_argument("--binary", default=str(ROOT / "target" / "release" / "laservs"))
    a = args.parse_args()
    tmp = Path(tempfile.mkdtemp())
    cli, py = [], []
    for i in range(a.repeats):
        out = tmp / f"cli-{i}"
        started = time.perf_counter()
        subprocess.run(
            [a.binary, "run", a.config, "--trials", str(a.trials), "--out", str(out), "--quiet"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        cli.append(time.perf_counter() - started)
        started = time.perf_counter()
        report = laservs.run(a.config, trials=a.trials, out=tmp / f"py-{i}", progress=False)
        py.append(time.perf_counter() - started)
        same = (out / "trials.parquet").read_bytes() == (report.dir / "trials.parquet").read_bytes()
        print(f"run {i}: binary {cli[-1]:.2f} s, laservs.run {py[-1]:.2f} s, same table: {same}")
        if not same:
            sys.exit("the tables differ")
    c, p = statistics.median(cli), statistics.median(py)
    print(f"{Path(a.config).name}, {a.trials} trials: median binary {c:.2f} s, "
          f"laservs.run {p:.2f} s, ratio {p / c:.3f}")


if __name__ == "__main__":
    main()
