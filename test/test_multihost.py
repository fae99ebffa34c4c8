"""Multi-host: plant + recorder on host A, controller on host B, planner on host C, discovery by unicast peers;
the lockstep bag equals the single-host bag of the same scenario, payload by payload.

The three hosts are network namespaces on one bridged subnet 10.231.0.0/24 (rosproc.HostNetwork: veth
pairs to a bridge in a fourth namespace; nothing outside these namespaces is touched, everything is removed
at the end). Each host loads a Fast DDS XML profile (rosproc.fastdds_udp_profile, the recipe of
docs/MULTIHOST.md): UDPv4 only — no shared memory, so every message really crosses the veths —, initial
peers = the three host addresses, a metatraffic unicast locator, hence no multicast socket at all;
ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT in these namespaces only (any other value makes rmw_fastrtps
override the profile's discovery settings). The test checks that no process bound the domain's multicast
discovery port, that the bytes on every host's eth0 are those of a real run, and that the bag payloads are
byte-identical to those of a single-host `millbot run` (see test_faults_determinism for what is compared).
The nodes are the runner's executables with the runner's params files (runner.write_node_params).
"""

from __future__ import annotations

import time
from pathlib import Path

from millbot_bringup import bagio
from millbot_bringup.runner import node_command
from millbot_graph import params_files, payload_differences, raw_payloads, write_scenario
from rosproc import HostNetwork, RosGraph, unique_domain_id

PLACEMENT = {"recorder": "a", "plant": "a", "controller": "b", "planner": "c"}


def test_multihost_lockstep_bag_equals_the_single_host_bag(ros_graph: RosGraph, tmp_path: Path) -> None:
    scenario = write_scenario(tmp_path / "multihost.yaml", duration=0.5)
    single = ros_graph.start(
        "single_host_run", ["millbot", "run", str(scenario), "-o", str(tmp_path / "single"), "--quiet"]
    )
    assert single.wait(timeout=90) == 0, single.output()

    domain = unique_domain_id()
    files = params_files(scenario, tmp_path / "multi")
    with HostNetwork(tmp_path, ("a", "b", "c"), domain) as net:
        before = {host: net.interface_bytes(host) for host in net.hosts}
        started = time.monotonic()
        nodes = {name: net.hosts[host].start(name, node_command(name, files[name])) for name, host in PLACEMENT.items()}
        nodes["plant"].wait_for(r"1 recorder\(s\) subscribed: publishing step 0", timeout=60)
        multicast_port = 7400 + 250 * domain  # RTPS PB + DG·domain: the SPDP multicast port
        bound = {host: net.udp_ports(host) for host in net.hosts}
        assert nodes["recorder"].wait(timeout=90) == 0, nodes["recorder"].output()
        elapsed = time.monotonic() - started
        traffic = {host: tuple(n - b for n, b in zip(net.interface_bytes(host), before[host])) for host in net.hosts}
    assert all(multicast_port not in ports for ports in bound.values()), (multicast_port, bound)
    assert all(any(7410 + 250 * domain <= p < 7410 + 250 * domain + 20 for p in ports) for ports in bound.values()), (
        bound
    )
    # B gets 501 states and sends 501 commands (+ controller states); C sends the plan; A carries both
    assert all(received > 100_000 and sent > 10_000 for received, sent in (traffic["a"], traffic["b"])), traffic
    assert traffic["c"][1] > 100_000, traffic  # the plan: 501 trajectory points, the tool path

    multi = bagio.read_run(tmp_path / "multi" / "bag")
    assert multi.complete
    a, b = raw_payloads(tmp_path / "single" / "bag"), raw_payloads(multi.bag)
    assert not payload_differences(a, b), payload_differences(a, b)
    assert len(b["/joint_states"]) == 501
    print(
        f"multi-host run (3 hosts, unicast discovery): {elapsed:.1f} s wall incl. start-up; bytes (rx, tx) per host "
        f"{traffic}"
    )
