"""Test hosts on one machine: network namespaces on a bridge (the "switch"), the processes
started in them, and a close() that removes all of it whatever state it was left in."""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass

#: Every namespace this module makes is named ``<PREFIX><pid of its maker>-<host>``.
PREFIX = "wpmh"
_NAME = re.compile(rf"^{PREFIX}(\d+)-")


class NetnsError(RuntimeError):
    """An ``ip`` command failed; the message has the command and what it printed."""


def ip(*args: str) -> str:
    """Run ``ip ARGS``; its stdout, NetnsError with its stderr if it fails."""
    out = subprocess.run(["ip", *args], capture_output=True, text=True)
    if out.returncode:
        raise NetnsError(f"ip {' '.join(args)}: {out.stderr.strip() or out.returncode}")
    return out.stdout


def cannot_make_namespaces() -> str | None:
    """Why this process cannot build test hosts here (not root, no ``ip``, the kernel or
    sandbox refuses a namespace), or None when it can."""
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    if shutil.which("ip") is None:
        return "no 'ip' command (Debian package iproute2)"
    probe = f"{PREFIX}{os.getpid()}-probe"
    try:
        ip("netns", "add", probe)
    except NetnsError as err:
        return f"cannot make a network namespace: {err}"
    ip("netns", "del", probe)
    return None


def namespace_pids(netns: str) -> list[int]:
    """The processes in a namespace (``ip netns pids``), [] when it is gone."""
    try:
        return [int(p) for p in ip("netns", "pids", netns).split()]
    except NetnsError:
        return []


def command_line(pid: int) -> str:
    """A process's command line, words joined by spaces ("" once it has exited)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as handle:
            return handle.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _kill_namespace(netns: str) -> None:
    # SIGKILL whatever is still inside: only processes this module's namespaces hold.
    for pid in namespace_pids(netns):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def remove_orphans() -> list[str]:
    """Delete namespaces of this module whose maker has died (a test run killed before it
    could clean up), and the processes in them; the names removed."""
    removed = []
    for line in ip("netns", "list").splitlines():
        name = line.split()[0] if line.split() else ""
        match = _NAME.match(name)
        if match is None or os.path.exists(f"/proc/{match.group(1)}"):
            continue
        _kill_namespace(name)
        ip("netns", "del", name)
        removed.append(name)
    return removed


@dataclass(frozen=True)
class Host:
    """A test host: its namespace, its address on the test subnet, its switch port."""

    name: str
    netns: str
    address: str
    port: str


class Network:
    """A switch (a bridge in a namespace of its own) and hosts, each a namespace with
    loopback and one veth link (``eth0``) to a switch port. Addresses exist only inside
    these namespaces. Use as a context manager, or call close(): it stops every process
    started with popen() (process group: SIGINT, then SIGKILL after ``grace`` seconds),
    kills anything else still inside the namespaces, and deletes them.
    """

    def __init__(self, subnet: str = "10.231.0", prefix_len: int = 24):
        self.tag = f"{PREFIX}{os.getpid()}"
        self.subnet, self.prefix_len = subnet, prefix_len
        self.hosts: dict[str, Host] = {}
        self.processes: list[subprocess.Popen] = []
        self._namespaces: list[str] = []
        self.switch = self._namespace("switch")
        ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
        ip("-n", self.switch, "link", "set", "br0", "up")

    def __enter__(self) -> "Network":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    def _namespace(self, name: str) -> str:
        netns = f"{self.tag}-{name}"
        ip("netns", "add", netns)
        self._namespaces.append(netns)
        ip("-n", netns, "link", "set", "lo", "up")
        return netns

    def add_host(self, name: str, last_octet: int) -> Host:
        """A host ``name`` at ``<subnet>.<last_octet>``, linked to the switch."""
        netns = self._namespace(name)
        port = f"p{len(self.hosts)}"
        address = f"{self.subnet}.{last_octet}"
        ip("-n", self.switch, "link", "add", port, "type", "veth", "peer", "name", "eth0",
           "netns", netns)
        ip("-n", self.switch, "link", "set", port, "master", "br0")
        ip("-n", self.switch, "link", "set", port, "up")
        ip("-n", netns, "addr", "add", f"{address}/{self.prefix_len}", "dev", "eth0")
        ip("-n", netns, "link", "set", "eth0", "up")
        host = Host(name, netns, address, port)
        self.hosts[name] = host
        return host

    def unplug(self, host: Host) -> None:
        """Cut the host's link at the switch, as a pulled cable: nothing in or out."""
        ip("-n", self.switch, "link", "set", host.port, "down")

    def plug(self, host: Host) -> None:
        """Restore the host's link."""
        ip("-n", self.switch, "link", "set", host.port, "up")

    def sysctl(self, host: Host, key: str, value: str) -> None:
        """Set a per-namespace sysctl (``net.*``) inside the host only."""
        subprocess.run(["ip", "netns", "exec", host.netns, "sysctl", "-qw", f"{key}={value}"],
                       check=True, capture_output=True)

    def popen(self, host: Host, argv: list[str], env: dict[str, str],
              **kwargs) -> subprocess.Popen:
        """Start ``argv`` inside the host's namespace (``ip netns exec``) in a process
        group of its own, to be stopped by close()."""
        proc = subprocess.Popen(["ip", "netns", "exec", host.netns, *argv], env=env,
                                start_new_session=True, **kwargs)
        self.processes.append(proc)
        return proc

    def find(self, host: Host, *words: str) -> list[int]:
        """Processes in the host's namespace whose command line has every one of words."""
        return [pid for pid in namespace_pids(host.netns)
                if all(w in command_line(pid) for w in words)]

    def stop(self, grace: float = 8.0) -> None:
        """SIGINT every started process group, SIGKILL those still up after ``grace`` s."""
        for proc in self.processes:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + grace
        for proc in self.processes:
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()

    def close(self, grace: float = 8.0) -> None:
        """Stop everything and delete every namespace made; safe to call twice."""
        try:
            self.stop(grace)
        finally:
            # Nodes roslaunch started sit in sessions of their own: sweep the namespaces.
            for netns in reversed(self._namespaces):
                _kill_namespace(netns)
            time.sleep(0.1)
            errors = []
            for netns in reversed(self._namespaces):
                try:
                    ip("netns", "del", netns)
                except NetnsError as err:
                    errors.append(str(err))
            self._namespaces.clear()
            self.processes.clear()
            if errors:
                raise NetnsError("; ".join(errors))
