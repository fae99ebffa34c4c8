"""Bag IO (no rclpy) in one import point: record millbot runs into one rosbag2 MCAP bag, load them as numpy arrays.

The code lives in ``bag_types`` (layout, custom-metadata keys, errors, ``Run``), ``bag_writer`` (``BagWriter``,
crash-safe; ``write_run``), ``bag_reader`` (``read_run``, ``raw_messages``, ``bag_problems``) and ``bag_recovery``
(``recover`` for cut-off bags); the modules of millbot_bringup import from those. This module re-exports their
public API because many callers use writer, reader and recovery together as ``bagio.…``: 13 test modules,
bench/bench_bringup_bags.py, scripts/soak.py, and the message of ``read_run``'s TruncatedBagError, which names
``millbot_bringup.bagio.recover``.
"""

from __future__ import annotations

from .bag_reader import bag_problems, raw_messages, read_run
from .bag_recovery import recover
from .bag_types import (
    COMPLETE_KEY,
    RUN_INFO_KEY,
    SCENARIO_KEY,
    STOP_REASON_KEY,
    BagError,
    ControllerState,
    DamagedBagError,
    JointSeries,
    NotAMillbotBagError,
    Run,
    Series,
    ToolPathSeries,
    Trajectory,
    TruncatedBagError,
)
from .bag_writer import COMPRESSIONS, BagWriter, close_pending_chunk, write_run

__all__ = [
    "COMPLETE_KEY",
    "COMPRESSIONS",
    "RUN_INFO_KEY",
    "SCENARIO_KEY",
    "STOP_REASON_KEY",
    "BagError",
    "BagWriter",
    "ControllerState",
    "DamagedBagError",
    "JointSeries",
    "NotAMillbotBagError",
    "Run",
    "Series",
    "ToolPathSeries",
    "Trajectory",
    "TruncatedBagError",
    "bag_problems",
    "close_pending_chunk",
    "raw_messages",
    "read_run",
    "recover",
    "write_run",
]
