"""Hosts on one machine: Linux network namespaces joined by a bridge (`run_scenario.sh --netns`).

Each process of a run gets a namespace of its own, as if it ran on its own computer: its
own network stack with one interface (a veth pair's end) on the subnet 10.200.T.0/24 of
a bridge in the root namespace (T: the run's tag, its ROS_DOMAIN_ID, so that runs side by
side never share a subnet).  Nothing but that subnet joins them: no loopback between
processes, and no shared memory transport (Fast DDS is given UDP only).  Discovery is
unicast: every participant is given every host's address as an initial peer
(`profile`), which is what ROS_STATIC_PEERS does for a network that multicast does not
cross.

Everything made is written to a state file as it is made, so that `remove` (and the
launcher's reaper, after a SIGKILL of the launcher) deletes exactly that, and a step
that fails deletes what came before it.  Needs root and iproute2's `ip`.  No rclpy here.
"""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

PEERS_PER_HOST = 4        # participants per namespace discovery probes (the shore host holds 2)


class HostsError(RuntimeError):
    """A step of the set-up failed: the message names the step and ip's reason."""


def unavailable() -> str:
    """'' where namespaces can be made, else why not."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    if shutil.which("ip") is None:
        return "no 'ip' command (iproute2)"
    return ""


class Hosts:
    def __init__(self, tag: int, names: list[str], state_file: Path):
        if not 1 <= tag <= 232:
            raise HostsError(f"tag {tag}: must be a ROS_DOMAIN_ID in 1..232")
        if len(names) > 250:
            raise HostsError(f"{len(names)} hosts: a /24 subnet holds at most 250")
        self.tag, self.names, self.state = tag, list(names), Path(state_file)
        self.bridge = f"usvb{tag}"
        self.ns = {nm: f"usv{tag}_{nm}" for nm in names}
        self.address = {nm: f"10.200.{tag}.{i + 1}" for i, nm in enumerate(names)}

    def _ip(self, what: str, *args: str) -> None:
        r = subprocess.run(["ip", *args], capture_output=True, text=True)
        if r.returncode != 0:
            raise HostsError(f"{what}: ip {' '.join(args)}: {r.stderr.strip() or f'exit {r.returncode}'}")

    def _made(self, kind: str, name: str) -> None:
        with open(self.state, "a") as f:
            f.write(f"{kind} {name}\n")

    def create(self) -> None:
        """Make the bridge and every namespace; on a failure, remove what was made and raise."""
        self.state.write_text("")
        try:
            self._ip(f"making the bridge {self.bridge}", "link", "add", self.bridge, "type", "bridge")
            self._made("link", self.bridge)
            self._ip("bringing the bridge up", "link", "set", self.bridge, "up")
            for i, nm in enumerate(self.names):
                ns, veth = self.ns[nm], f"usv{self.tag}h{i}"
                self._ip(f"making the namespace {ns}", "netns", "add", ns)
                self._made("netns", ns)
                self._ip(f"joining {ns} to the bridge", "link", "add", veth, "type", "veth", "peer", "name", "eth0",
                         "netns", ns)
                self._made("link", veth)
                self._ip(f"joining {ns} to the bridge", "link", "set", veth, "master", self.bridge, "up")
                self._ip(f"addressing {ns}", "-n", ns, "addr", "add", f"{self.address[nm]}/24", "dev", "eth0")
                self._ip(f"bringing {ns} up", "-n", ns, "link", "set", "eth0", "up")
                self._ip(f"bringing {ns} up", "-n", ns, "link", "set", "lo", "up")
        except HostsError:
            self.remove()
            raise

    def wrap(self, name: str) -> list[str]:
        """The command prefix that runs a program on host `name`."""
        return ["ip", "netns", "exec", self.ns[name]]

    def profile(self, path: Path) -> Path:
        """A Fast DDS profile: UDP only, every host an initial peer."""
        peers = "\n".join(f"          <locator><udpv4><address>{a}</address></udpv4></locator>"
                          for a in self.address.values())
        path.write_text(f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- written by run_scenario.sh --netns: UDP over the hosts' subnet, no shared memory,
     discovery by unicast to every host (usv_formation/netns.py) -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>usv_hosts</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>{PEERS_PER_HOST}</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="usv_formation_hosts" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>usv_hosts</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <initialPeersList>
{peers}
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
""")
        return path

    def remove(self) -> None:
        remove_listed(self.state)


def remove_listed(state_file: Path) -> None:
    """Delete every namespace and link a state file lists (the latest first); what is
    already gone is skipped.  The file goes too."""
    try:
        made = [line.split(" ", 1) for line in Path(state_file).read_text().splitlines() if " " in line]
    except OSError:
        return
    for kind, name in reversed(made):
        args = ["netns", "del", name] if kind == "netns" else ["link", "del", name]
        subprocess.run(["ip", *args], capture_output=True)
    Path(state_file).unlink(missing_ok=True)
