"""Ray for exoped: a local instance on loopback, a cluster joined with its token, Tune's fit.

Two things of Ray 2.61 decide how a study reaches Ray (``docs/cluster.md``, "Ray's network
and its token"):

- **The node address.** Ray replaces a loopback node address (``--node-ip-address=127.0.0.1``,
  ``ray.init(_node_ip_address=...)``) by the machine's own (``services.resolve_ip_for_localhost``
  calls ``get_node_ip_address``), and a node at a non-loopback address listens on every
  interface. ``get_node_ip_address`` answers 127.0.0.1 only in Ray's local-only mode
  (``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0``, the default on macOS and Windows); a node at
  127.0.0.1 listens on loopback alone. A local instance (no ``--address``) is therefore started
  in that mode: nothing of it is reachable from the network. The mode refuses worker nodes,
  so a cluster is left to Ray's own choice of address.
- **Token authentication**, on by default: every process of a cluster needs the cluster's
  token (``~/.ray/auth_token``, or the file ``RAY_AUTH_TOKEN_PATH`` names, or
  ``RAY_AUTH_TOKEN``). A local ``ray.init()`` makes one if none exists; ``ray start`` does
  not, and a joining process without the right token gets a Ray traceback. Here it gets
  ``ClusterAuthError``, one line naming the fix; authentication is never turned off.
"""

from __future__ import annotations

import datetime as dt
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "LOCAL_ONLY",
    "ClusterAuthError",
    "connect",
    "fit",
    "keep_local_on_loopback",
    "prepare",
    "require_token",
    "start_node",
]

#: Ray's switch of its local-only mode (read when ``ray`` is imported): "0" gives every node
#: the address 127.0.0.1, and its servers listen on loopback alone.
LOCAL_ONLY = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
_TOKEN_HELP = (
    "the head's token (`ray get-auth-token` on the head) must be on this machine: in "
    "~/.ray/auth_token, in a file that RAY_AUTH_TOKEN_PATH names, or in RAY_AUTH_TOKEN "
    "(docs/cluster.md, 'Ray's network and its token')"
)


class ClusterAuthError(RuntimeError):
    """A Ray cluster's token is missing here, or is not the cluster's (one line, the fix)."""


def _quiet() -> None:
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # Ray reports nothing outside


def keep_local_on_loopback() -> None:
    """Ray's local-only mode for a local instance (its node at 127.0.0.1, listening on
    loopback alone). Call it before ``ray`` is imported: Ray reads the switch once."""
    os.environ[LOCAL_ONLY] = "0"
    if "ray" in sys.modules:
        from ray._private import ray_constants  # where Ray keeps the switch it read

        if ray_constants.ENABLE_RAY_CLUSTER:
            warnings.warn(
                "ray was imported before the local instance was set up: it will listen on "
                "every interface of this machine, not on loopback alone",
                RuntimeWarning,
                stacklevel=2,
            )


def prepare(address: str | None) -> None:
    """What a study or sweep does before it writes anything: a local instance (``address``
    None) set up for loopback, before Ray is imported; a cluster's token checked here."""
    _quiet()
    if address is None:
        keep_local_on_loopback()
    else:
        require_token(f"the Ray cluster at {address}")


def _token_required() -> bool:
    """Token authentication is on and no token is found here (in Ray's places for it)."""
    from ray._raylet import AuthenticationMode, AuthenticationTokenLoader, get_authentication_mode

    if get_authentication_mode() != AuthenticationMode.TOKEN:
        return False
    try:
        return not AuthenticationTokenLoader.instance().has_token(ignore_auth_mode=True)
    except Exception as e:  # RAY_AUTH_TOKEN_PATH naming a missing file, for one
        raise ClusterAuthError(f"Ray's token cannot be read ({e}); {_TOKEN_HELP}") from e


def require_token(what: str) -> None:
    """Raise ``ClusterAuthError`` if token authentication is on and this machine has no
    token; ``what`` names what needs it ("the Ray cluster at HOST:PORT")."""
    if _token_required():
        raise ClusterAuthError(
            f"{what} uses token authentication and no token is here: {_TOKEN_HELP}"
        )


def _rejected(what: str) -> ClusterAuthError:
    return ClusterAuthError(
        f"{what} refused this machine's token (not the cluster's): {_TOKEN_HELP}"
    )


def connect(address: str | None, num_cpus: int | None = None) -> bool:
    """Join the Ray cluster at ``address`` (``auto``, ``ray://host:port``, ``host:port``), or
    start a local instance on loopback with ``num_cpus`` (default: this machine's cores) when
    it is None. Returns whether this call started Ray (then the caller shuts it down).

    Raises:
        ClusterAuthError: the cluster's token is missing here or is not the cluster's.
    """
    _quiet()
    if address is None:
        keep_local_on_loopback()
    import ray
    from ray.exceptions import AuthenticationError

    if ray.is_initialized():
        return False
    if address is None:
        cpus = num_cpus if num_cpus is not None else len(os.sched_getaffinity(0))
        ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False)
        return True
    if num_cpus is not None:
        raise ValueError("num_cpus applies to a local Ray instance, not to --address")
    what = f"the Ray cluster at {address}"
    require_token(what)
    try:
        ray.init(address=address, log_to_driver=False)
    except AuthenticationError as e:
        raise _rejected(what) from e
    return True


def start_node(ray_start_args: Sequence[str]) -> None:
    """``ray start`` with ``ray_start_args`` (a head with ``--head``, a worker with
    ``--address=HEAD:PORT``), after checking that this machine has the cluster's token.

    Raises:
        ClusterAuthError: no token here, or (a worker) the head refused it.
    """
    _quiet()
    args = list(ray_start_args)
    head = "--head" in args
    address = next((a.split("=", 1)[1] for a in args if a.startswith("--address=")), None)
    if address is None and "--address" in args[:-1]:
        address = args[args.index("--address") + 1]
    what = "a Ray head" if head else f"the Ray cluster at {address}"
    if not head:
        require_token(what)
    elif _token_required():  # a head has no cluster to take a token from yet
        raise ClusterAuthError(
            "Ray's token authentication is on and no token is here: make one with "
            "`ray get-auth-token --generate` (it writes ~/.ray/auth_token), then put the same "
            "token on every node before starting it (docs/cluster.md, 'Ray's network and its "
            "token')"
        )
    from ray.exceptions import AuthenticationError
    from ray.scripts.scripts import cli

    try:
        cli.main(["start", *args], prog_name="ray", standalone_mode=False)
    except AuthenticationError as e:
        raise _rejected(what) from e


def fit(
    trainable: Any,
    *,
    name: str,
    out: Path,
    retries: int,
    address: str | None,
    num_cpus: int | None,
    **tuner: Any,
) -> Any:
    """Run a Tune experiment of ``trainable`` on the cluster at ``address`` (or a local Ray
    instance of ``num_cpus`` CPUs, shut down at the end): Tune's state in ``out/tune``, each
    failed trial retried ``retries`` times; ``tuner`` are ``tune.Tuner``'s other arguments.
    Returns Tune's ``ResultGrid``."""
    started = connect(address, num_cpus)
    from ray import tune

    try:
        return tune.Tuner(
            trainable,
            run_config=tune.RunConfig(
                name=f"{name}_{dt.datetime.now():%Y%m%d-%H%M%S}",
                storage_path=str(out / "tune"),
                failure_config=tune.FailureConfig(max_failures=retries),
                verbose=1,
            ),
            **tuner,
        ).fit()
    finally:
        if started:
            import ray

            ray.shutdown()
