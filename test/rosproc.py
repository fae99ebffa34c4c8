"""Run ROS 2 node processes for a test in a private network namespace, and always clean them up.

Recipe (measured on this machine, Fast DDS from the PyPI Jazzy wheels, as root):

- ``unshare -n`` gives a process its own network namespace with only a loopback device, which is DOWN:
  ``ip link set lo up`` is needed first, or nothing is discovered at all.
- Two processes started with *separate* ``unshare -n`` never discover each other (discovery is UDP on
  each namespace's own loopback), so every process of one test must share ONE namespace: a holder
  process ``unshare -n bash -c 'ip link set lo up; echo ready; exec sleep infinity'`` owns it and each
  node is started as ``nsenter --net=/proc/<holder>/ns/net <argv>``. nsenter only calls setns() and
  execs the program, so the Popen pid *is* the node's pid and signals reach the node directly.
- DDS runs over UDPv4 only (``fastdds_udp_profile``: bound to 127.0.0.1, unicast discovery, 4 MB socket
  buffers; ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, since LOCALHOST makes rmw_fastrtps add its
  shared-memory transport whatever the profile says). Shared memory lives in /dev/shm, which namespaces do
  not separate: a SIGKILLed node's segments stayed there, a reader's full port dropped samples that only the
  (killed) writer could repair, and discovery through it crosses namespaces (docs/ARCHITECTURE.md, "A node
  killed with SIGKILL"). Every test still gets its own ROS_DOMAIN_ID (``unique_domain_id``); a test that
  wants shared memory on purpose uses ``shm_domain_id``.
- Environment: scripts/env.sh (AMENT_PREFIX_PATH, RMW) plus the UDP profile's variables and PYTHONPATH = the
  five source packages, so nodes run the working tree without a rebuild.

Fixture ``ros_graph`` yields a ``RosGraph`` (namespace + started processes); at teardown every process
still running gets SIGINT, then SIGKILL after a timeout, and the holder is killed — also when the test
failed. Processes are only ever signalled by their own pid (or, for one started with ``new_session``, by
the process group it leads, which is how a terminal delivers Ctrl-C). Every holder and node also gets
PR_SET_PDEATHSIG = SIGKILL, so even a killed pytest leaves no namespace or node behind.

``HostNetwork`` makes several such namespaces into test *hosts* joined by veth pairs to a Linux bridge
that lives in one more namespace (nothing is created in the machine's own namespace; killing the holders
removes namespaces, veths and bridge). Each host gets a private address 10.231.0.<i+1>/24 on its ``eth0``.
Measured with the Jazzy wheels (Fast DDS 2.14): the default LOCALHOST discovery does not cross hosts;
discovery by unicast peers works either with ``ROS_STATIC_PEERS`` or with a Fast DDS XML profile
(``fastdds_udp_profile``: UDPv4 only, initial peers, metatraffic unicast locator → no multicast
socket at all) loaded through ``FASTRTPS_DEFAULT_PROFILES_FILE`` with ``ROS_AUTOMATIC_DISCOVERY_RANGE=
SYSTEM_DEFAULT`` (otherwise rmw_fastrtps overrides the profile's discovery settings).
"""

from __future__ import annotations

import ctypes
import itertools
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_DOMAIN_COUNTER = itertools.count()
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """preexec_fn: the child gets SIGKILL when the test process dies (kept across exec)."""
    ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


def _live_processes_where(field: int, value: int) -> list[int]:
    """Pids of the live (not zombie) processes whose /proc/<pid>/stat field ``field`` (after the command name:
    0 state, 1 parent pid, 2 process group) equals ``value``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[field]) == value and fields[0] != "Z":
                pids.append(int(entry.name))
    return sorted(pids)


def child_pids(pid: int) -> list[int]:
    """Pids of the live processes whose parent is ``pid`` (from /proc)."""
    return _live_processes_where(1, pid)


def alive(pid: int) -> bool:
    """True if ``pid`` exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def group_members(pgid: int) -> list[int]:
    """Pids of the live processes in process group ``pgid``."""
    return _live_processes_where(2, pgid)


def unique_domain_id() -> int:
    """A ROS_DOMAIN_ID in 110..209 (valid for Fast DDS' port mapping), different per call and process."""
    return 110 + (os.getpid() * 7 + next(_DOMAIN_COUNTER)) % 100


def shm_domain_id() -> int:
    """A ROS_DOMAIN_ID in 210..229 for a graph that uses Fast DDS shared memory: discovery also runs through
    /dev/shm, which network namespaces do not separate, so it must not meet another graph's domain (the
    runner's 100..199, unique_domain_id's 110..209)."""
    return 210 + (os.getpid() + next(_DOMAIN_COUNTER)) % 20


def ros_environment(domain_id: int) -> dict[str, str]:
    """The environment of scripts/env.sh, the source packages on PYTHONPATH and ``domain_id``."""
    dump = subprocess.run(
        ["bash", "-c", f"source {ROOT / 'scripts' / 'env.sh'} && env -0"], check=True, capture_output=True
    ).stdout
    env = dict(item.split("=", 1) for item in dump.decode().split("\0") if "=" in item)
    sources = [str(p) for p in sorted((ROOT / "src").iterdir()) if p.is_dir()]
    env["PYTHONPATH"] = os.pathsep.join(sources + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"
    return env


class NodeProcess:
    """One process of the graph; its stdout and stderr go to ``log_path``."""

    def __init__(
        self, name: str, argv: Sequence[str], env: dict[str, str], log_path: Path, new_session: bool = False
    ) -> None:
        self.name = name
        self.log_path = log_path
        self._log = log_path.open("wb")
        self.popen = subprocess.Popen(
            argv,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=new_session,
            preexec_fn=_die_with_parent,
        )

    @property
    def pid(self) -> int:
        """The node's pid (nsenter execs the program)."""
        return self.popen.pid

    def output(self) -> str:
        """Everything the process printed so far."""
        return self.log_path.read_text(errors="replace")

    def wait_for(self, pattern: str, timeout: float = 60.0) -> re.Match:
        """Wait until the output matches ``pattern``; fails the test (with the output) on timeout or exit."""
        deadline = time.monotonic() + timeout
        regex = re.compile(pattern)
        while True:
            match = regex.search(self.output())
            if match:
                return match
            if self.popen.poll() is not None:
                pytest.fail(
                    f"{self.name} exited with {self.popen.returncode} before printing {pattern!r}:\n{self.output()}"
                )
            if time.monotonic() > deadline:
                pytest.fail(f"{self.name} did not print {pattern!r} within {timeout} s:\n{self.output()}")
            time.sleep(0.05)

    def wait(self, timeout: float = 20.0) -> int:
        """Wait for the process to exit by itself; fails the test on timeout."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{self.name} still running after {timeout} s:\n{self.output()}")

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` to the process (by pid); SIGKILL if it has not exited after ``timeout``; return code."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._log.close()
        return self.popen.returncode


class Namespace:
    """A network namespace with loopback up, owned by a holder process (gone when the holder is killed)."""

    def __init__(self) -> None:
        self.holder = subprocess.Popen(
            ["unshare", "-n", "bash", "-c", "ip link set lo up && echo ready && exec sleep infinity"],
            stdout=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            preexec_fn=_die_with_parent,
        )
        if self.holder.stdout.readline().strip() != b"ready":
            self.holder.kill()
            self.holder.wait()
            raise RuntimeError("could not create a network namespace with loopback up (needs root: unshare -n)")

    @property
    def pid(self) -> int:
        """The holder's pid (its /proc/<pid>/ns/net is the namespace)."""
        return self.holder.pid

    def command(self, argv: Sequence[str]) -> list[str]:
        """``argv`` run inside the namespace (nsenter execs it: same pid)."""
        return ["nsenter", f"--net=/proc/{self.holder.pid}/ns/net", *argv]

    def run(self, *argv: str) -> str:
        """Run a short command (``ip ...``) in the namespace; its stdout; RuntimeError naming it on failure."""
        done = subprocess.run(self.command(argv), capture_output=True, text=True, timeout=30)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr.strip()}")
        return done.stdout

    def close(self) -> None:
        """Kill the holder: the namespace and the interfaces in it disappear."""
        if self.holder.poll() is None:
            self.holder.kill()
        self.holder.wait()


class RosGraph:
    """A private network namespace and the node processes started in it (see module docstring); DDS over UDP
    unless ``shared_memory``."""

    def __init__(
        self,
        log_dir: Path,
        domain_id: int | None = None,
        env: dict[str, str] | None = None,
        prefix: str = "",
        shared_memory: bool = False,
    ) -> None:
        self.log_dir = log_dir
        self.prefix = prefix
        if shared_memory:  # as a user runs the graph: scripts/env.sh's LOCALHOST discovery, shared memory included
            self.env = {**ros_environment(shm_domain_id() if domain_id is None else domain_id), **(env or {})}
        else:
            self.env = {
                **ros_environment(unique_domain_id() if domain_id is None else domain_id),
                **self.udp_environment(LOOPBACK, (LOOPBACK,)),
                **(env or {}),
            }
        self.namespace = Namespace()
        self.holder = self.namespace.holder
        self.processes: list[NodeProcess] = []

    def udp_environment(self, own_address: str, peers: Sequence[str]) -> dict[str, str]:
        """Environment for DDS over UDPv4 only on ``own_address`` (fastdds_udp_profile, written to the log
        directory); SYSTEM_DEFAULT, because any other discovery range makes rmw_fastrtps replace the profile's
        transports (LOCALHOST adds shared memory)."""
        profile = fastdds_udp_profile(self.log_dir / f"{self.prefix}fastdds_udp.xml", own_address, peers)
        return {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT", "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile)}

    def start(
        self, name: str, argv: Sequence[str], new_session: bool = False, env: dict[str, str] | None = None
    ) -> NodeProcess:
        """Start ``argv`` inside the namespace with the graph's environment (plus ``env``)."""
        process = NodeProcess(
            self.prefix + name,
            self.namespace.command(argv),
            {**self.env, **(env or {})},
            self.log_dir / f"{self.prefix}{name}.log",
            new_session,
        )
        self.processes.append(process)
        return process

    def python(self, name: str, *args: str) -> NodeProcess:
        """Start ``python <args>`` (the venv interpreter running the tests) in the namespace."""
        return self.start(name, [sys.executable, *args])

    def close(self, timeout: float = 5.0) -> None:
        """Stop every process still running (SIGINT, then SIGKILL), then the namespace holder."""
        for process in self.processes:
            process.stop(signal.SIGINT, timeout)
        self.namespace.close()

    def __enter__(self) -> RosGraph:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


class HostNetwork:
    """Test hosts (one RosGraph each) on one bridged subnet 10.231.0.0/24 (see module docstring)."""

    def __init__(self, log_dir: Path, hosts: Sequence[str], domain_id: int, env: dict[str, str] | None = None) -> None:
        self.switch = Namespace()
        self.hosts: dict[str, RosGraph] = {}
        self.addresses: dict[str, str] = {}
        try:
            self.switch.run("ip", "link", "add", "br0", "type", "bridge")
            self.switch.run("ip", "link", "set", "br0", "up")
            for index, host in enumerate(hosts):
                graph = self.hosts[host] = RosGraph(log_dir, domain_id, env, prefix=f"{host}-")
                address = self.addresses[host] = f"10.231.0.{index + 1}"
                self.switch.run("ip", "link", "add", f"port{index}", "type", "veth", "peer", "name", f"host{index}")
                self.switch.run("ip", "link", "set", f"host{index}", "netns", str(graph.namespace.pid))
                self.switch.run("ip", "link", "set", f"port{index}", "master", "br0", "up")
                graph.namespace.run("ip", "link", "set", f"host{index}", "name", "eth0")
                graph.namespace.run("ip", "addr", "add", f"{address}/24", "dev", "eth0")
                graph.namespace.run("ip", "link", "set", "eth0", "up")
            for host, graph in self.hosts.items():
                graph.env.update(graph.udp_environment(self.addresses[host], list(self.addresses.values())))
        except BaseException:
            self.close()
            raise

    def interface_bytes(self, host: str) -> tuple[int, int]:
        """(received, sent) bytes on the host's eth0 (/proc/net/dev read inside its namespace)."""
        for line in self.hosts[host].namespace.run("cat", "/proc/net/dev").splitlines():
            name, _, counters = line.partition(":")
            if name.strip() == "eth0":
                fields = counters.split()
                return int(fields[0]), int(fields[8])
        raise RuntimeError(f"host {host} has no eth0")

    def udp_ports(self, host: str) -> set[int]:
        """Local UDP ports bound inside the host's namespace."""
        ports = set()
        for line in self.hosts[host].namespace.run("cat", "/proc/net/udp").splitlines()[1:]:
            ports.add(int(line.split()[1].split(":")[1], 16))
        return ports

    def close(self) -> None:
        """Stop every host's processes, remove the hosts, then the bridge namespace."""
        for graph in self.hosts.values():
            graph.close()
        self.switch.close()

    def __enter__(self) -> HostNetwork:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


SOCKET_BUFFER_BYTES = 4 * 1024 * 1024  # = net.core.rmem_max/wmem_max on this machine (the kernel caps larger requests)
MAX_INITIAL_PEERS_RANGE = 32  # participant ids probed per peer address (rmw_fastrtps' LOCALHOST setting)
LOOPBACK = "127.0.0.1"


def fastdds_udp_profile(path: Path, own_address: str = LOOPBACK, peers: Sequence[str] = (LOOPBACK,)) -> Path:
    """Fast DDS XML profile: UDPv4 only (no shared memory), on ``own_address``'s interface only, discovery by
    unicast to ``peers``, no multicast, socket buffers of SOCKET_BUFFER_BYTES.

    The metatraffic unicast locator without a port makes Fast DDS listen on its well-known unicast port
    (7410 + 250·domain + 2·participant id) of ``own_address`` and open no multicast socket. The large
    receive buffer lets a reader that falls behind (a loaded recorder) queue ~4 MB of datagrams in the kernel,
    where they outlive a SIGKILLed writer (docs/ARCHITECTURE.md, "A node killed with SIGKILL").
    """
    peer_locators = "".join(f"<locator><udpv4><address>{peer}</address></udpv4></locator>" for peer in peers)
    path.write_text(f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp</transport_id><type>UDPv4</type>
      <sendBufferSize>{SOCKET_BUFFER_BYTES}</sendBufferSize><receiveBufferSize>{SOCKET_BUFFER_BYTES}</receiveBufferSize>
      <maxInitialPeersRange>{MAX_INITIAL_PEERS_RANGE}</maxInitialPeersRange>
      <interfaceWhiteList><address>{own_address}</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="millbot_udp" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports><transport_id>udp</transport_id></userTransports>
      <builtin>
        <metatrafficUnicastLocatorList><locator><udpv4><address>{own_address}</address></udpv4></locator></metatrafficUnicastLocatorList>
        <initialPeersList>{peer_locators}</initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
""")
    return path


@pytest.fixture
def ros_graph(tmp_path: Path) -> Iterator[RosGraph]:
    """A RosGraph for one test, torn down even when the test fails."""
    graph = RosGraph(tmp_path)
    try:
        yield graph
    finally:
        graph.close()
