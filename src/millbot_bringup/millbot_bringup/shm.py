"""Fast DDS shared-memory files in /dev/shm that no live process uses any more (left by SIGKILLed nodes).

With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps always adds Fast DDS's shared-memory transport.
It keeps data segments ``fastrtps_<16 hex>`` (+ ``_el`` lock file) and ports ``fastrtps_port<N>`` (+ ``_el``/``_sl``
lock file, ``sem.fastrtps_port<N>_mutex``) in /dev/shm, which is not namespaced. A process that is SIGKILLed
cannot remove its own; ``fastdds shm clean`` removes only files with an unlocked lock file, not the ports a
writer re-creates without one. Here a file is in use while a live process maps it or holds it open
(/proc/<pid>/maps, /proc/<pid>/fd), whatever its name; a file is identified by name and inode, so a port
re-created under an old name counts as new.
"""

from __future__ import annotations

import os
import re
from collections.abc import Collection
from pathlib import Path

SHM_DIR = Path("/dev/shm")
FASTDDS_FILE = re.compile(r"^(sem\.)?fastrtps_")


def fastdds_files(shm_dir: Path = SHM_DIR) -> set[tuple[str, int]]:
    """(name, inode) of every Fast DDS file in ``shm_dir``."""
    files = set()
    for entry in os.scandir(shm_dir) if shm_dir.is_dir() else ():
        if FASTDDS_FILE.match(entry.name):
            try:
                files.add((entry.name, entry.inode()))
            except OSError:  # removed meanwhile
                continue
    return files


def process_shm_files(pid: int | str, shm_dir: Path = SHM_DIR) -> set[str]:
    """Names of the Fast DDS files in ``shm_dir`` that process ``pid`` maps or holds open (empty if it is gone)."""
    prefix = f"{shm_dir}/"
    names = set()
    try:
        for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
            fields = line.split(maxsplit=5)  # address perms offset device inode [path]
            path = fields[5] if len(fields) == 6 else ""
            if path.startswith(prefix):
                names.add(path[len(prefix) :].removesuffix(" (deleted)"))
        for fd in os.scandir(f"/proc/{pid}/fd"):
            target = os.readlink(fd.path)
            if target.startswith(prefix):
                names.add(target[len(prefix) :])
    except OSError:  # the process ended while we looked
        pass
    return {name for name in names if FASTDDS_FILE.match(name)}


def files_in_use(shm_dir: Path = SHM_DIR, ignore: Collection[int] = ()) -> set[str]:
    """Names of the files in ``shm_dir`` that a live process (other than the pids ``ignore``) maps or holds open."""
    pids = (entry.name for entry in os.scandir("/proc") if entry.name.isdigit() and int(entry.name) not in ignore)
    return set().union(*(process_shm_files(pid, shm_dir) for pid in pids))


def remove_unused(since: set[tuple[str, int]], shm_dir: Path = SHM_DIR, ignore: Collection[int] = ()) -> list[str]:
    """Remove the Fast DDS files created after the snapshot ``since`` (fastdds_files) that no live process other
    than ``ignore`` uses; their names, sorted. (A process keeps the segments of its peers mapped after its own
    participant is gone: the runner ignores itself.)"""
    new = {name for name, _ in fastdds_files(shm_dir) - since}
    removed = sorted(new - files_in_use(shm_dir, ignore))
    for name in removed:
        try:
            (shm_dir / name).unlink()
        except FileNotFoundError:
            continue
    return removed
