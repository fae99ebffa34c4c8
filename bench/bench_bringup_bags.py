"""Bag IO and compare timings on three synthetic 60 s runs at 1 kHz (60 000 messages per stream topic)."""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from bringup_synthetic import make_run  # noqa: E402
from millbot_bringup import bagio, compare, mcap_index  # noqa: E402


def seconds(function) -> float:
    """Wall time of one call [s]."""
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        bags = []
        rows = []
        for i, law in enumerate(("id_pd", "id_pid", "fuzzy")):
            run = make_run(
                f"run{i}",
                duration=60.0,
                law=law,
                error=lambda t, i=i: np.outer(np.exp(-t) * 1e-3 * (i + 1), np.ones(6)),
            )
            bags.append(root / f"run{i}")
            rows.append(("write_run (1 bag, 360k messages)", seconds(lambda: bagio.write_run(bags[-1], run))))
        size = sum(f.stat().st_size for f in bags[0].iterdir()) / 2**20
        rows.append(
            (
                "read_indexed: locate all messages (1 bag)",
                seconds(lambda: mcap_index.read_indexed(bags[0] / "run0.mcap")),
            )
        )
        rows.append(("raw_messages, MCAP indexes (1 bag)", seconds(lambda: bagio.raw_messages(bags[0]))))
        rows.append(
            ("raw_messages, rosbags reader (1 bag)", seconds(lambda: bagio.raw_messages(bags[0], vectorised=False)))
        )
        rows.append(("read_run (1 bag)", seconds(lambda: bagio.read_run(bags[0]))))
        rows.append(("recover, streaming reader (1 bag)", seconds(lambda: bagio.recover(bags[0]))))
        rows.append(
            ("compare 3 bags, tables only", seconds(lambda: compare.compare_runs(bags, root / "a", figures=False)))
        )
        rows.append(("compare 3 bags, tables + figures", seconds(lambda: compare.compare_runs(bags, root / "b"))))
    print(f"bag size: {size:.1f} MiB (run0)")
    print(f"{'operation':<42} {'wall time (s)':>14}")
    for name, value in rows:
        print(f"{name:<42} {value:14.2f}")


if __name__ == "__main__":
    main()
