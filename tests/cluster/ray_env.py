"""What the Ray tests share: a token and an empty home folder of their own (the real
``~/.ray`` is never read or written), and a host with loopback alone for a cluster.

Ray 2.61 keeps a node on loopback only in its local-only mode, which refuses worker nodes
(``exoped_rl/studies/cluster/connection.py``); so a two-node cluster runs in a network namespace
that the test makes with loopback as its only interface: its nodes take the address 127.0.0.1,
and nothing of it can be reached from the machine's network. Where no namespace can be made (not
root, no ``ip``), the test that needs one is skipped with the reason.
"""

from __future__ import annotations

import contextlib
import ipaddress
import json
import os
import secrets
import shutil
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

#: The listening sockets of this network namespace: (address, port, pid, process name).
_LISTENING = """
import json, psutil
out = []
for c in psutil.net_connections("inet"):
    if c.status == psutil.CONN_LISTEN and c.pid:
        try:
            name = psutil.Process(c.pid).name()
        except psutil.Error:
            name = "?"
        out.append([c.laddr.ip, c.laddr.port, c.pid, name])
print(json.dumps(out))
"""


def ray_env(folder: Path) -> dict[str, str]:
    """The environment of a test's Ray processes: an empty home folder and a token of its
    own in ``folder`` (``RAY_AUTH_TOKEN_PATH``), no other Ray setting of the caller's."""
    home = folder / "home"
    home.mkdir(parents=True, exist_ok=True)
    token = folder / "auth_token"
    token.write_text(secrets.token_hex(32))  # as `ray get-auth-token --generate` makes one
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
    env.update(HOME=str(home), RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0")
    return env


def is_loopback(address: str) -> bool:
    """127.0.0.0/8 or ::1, also as an IPv4-mapped IPv6 address (``::ffff:127.0.0.1``)."""
    ip = ipaddress.ip_address(address)
    mapped = getattr(ip, "ipv4_mapped", None)
    return (mapped or ip).is_loopback


def listening(prefix: list[str] = ()) -> list[list]:
    """The listening TCP sockets of the network namespace that ``prefix`` runs in."""
    out = subprocess.run(
        [*prefix, sys.executable, "-c", _LISTENING],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


class LoopbackHost:
    """A network namespace with loopback alone: ``prefix`` runs a command in it. Its hosts
    file names this machine 127.0.0.1 (what Ray falls back to for its node address when no
    route leads out), whatever the machine's own file says."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.prefix = ["ip", "netns", "exec", name]
        self._etc = Path("/etc/netns") / name

    def create(self) -> None:
        subprocess.run(["ip", "netns", "add", self.name], check=True, capture_output=True)
        try:
            self._etc.mkdir(parents=True, exist_ok=True)
            hosts = f"127.0.0.1 localhost\n127.0.0.1 {socket.gethostname()}\n::1 localhost\n"
            (self._etc / "hosts").write_text(hosts)
            subprocess.run(
                ["ip", "-n", self.name, "link", "set", "lo", "up"], check=True, capture_output=True
            )
            # `ip netns exec` also mounts the hosts file and /sys: a sandbox may refuse that
            subprocess.run([*self.prefix, "true"], check=True, capture_output=True)
        except BaseException:
            self.remove()
            raise

    def remove(self) -> None:
        subprocess.run(["ip", "netns", "del", self.name], capture_output=True)
        shutil.rmtree(self._etc, ignore_errors=True)

    def interfaces(self) -> list[str]:
        out = subprocess.run(
            ["ip", "-n", self.name, "-o", "link"], capture_output=True, text=True, check=True
        )
        return [line.split(":")[1].strip() for line in out.stdout.splitlines()]

    def listening(self) -> list[list]:
        return listening(self.prefix)


@contextlib.contextmanager
def loopback_host(name: str) -> Iterator[LoopbackHost]:
    """A ``LoopbackHost`` for the test's time, removed after; the test is skipped with the
    reason where none can be made."""
    if shutil.which("ip") is None:
        pytest.skip("no `ip` (iproute2): no network namespace for the two-node cluster")
    host = LoopbackHost(name)
    try:
        host.create()
    except (subprocess.CalledProcessError, OSError) as e:
        detail = getattr(e, "stderr", b"") or str(e)
        detail = detail.decode(errors="replace") if isinstance(detail, bytes) else detail
        pytest.skip(f"cannot make a network namespace for the two-node cluster: {detail.strip()}")
    try:
        yield host
    finally:
        host.remove()


def home_ray_state() -> list[tuple[str, int]] | None:
    """The home folder's ``~/.ray``: its files and their modification times (None: none)."""
    root = Path.home() / ".ray"
    if not root.exists():
        return None
    return sorted((str(p.relative_to(root)), p.stat().st_mtime_ns) for p in root.rglob("*"))
