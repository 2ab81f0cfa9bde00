"""Connect to Ray: a local instance on this machine, or an existing cluster.

:func:`connect` is the one door every Ray user in farmcover goes through (``--ray`` evaluation and benchmarks,
RLlib training). Without an address it starts a private Ray instance bound to 127.0.0.1 (no dashboard, no
usage statistics) and shuts it down on exit; with ``auto`` or ``HOST:PORT`` it joins a cluster someone
started with ``ray start`` and only disconnects on exit. Mistakes (Ray missing, nothing listening at the
address, a token the cluster refuses) raise :class:`ClusterError`, which the CLI prints as one line.

Measured on 2 shared cores (load average 1.1 to 1.4): ``import ray`` takes 0.7 s, a local start with
2 CPUs 4.7 to 9 s, the first two tasks 1 s (worker processes starting), the shutdown 1.3 s.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from farmcover.errors import FarmcoverError

RAY_EXTRA_HINT = "pip install -c constraints.txt -e '.[ray]' (the farmcover[ray] extra)"
"""How to install Ray, quoted by every error that finds it missing."""

PROBE_TIMEOUT_S = 5.0
"""How long the TCP probe of a cluster's GCS port waits before the address is declared unreachable."""

QUIET_ENV = {
    # nothing phones home: Ray's usage statistics are opt-out
    "RAY_USAGE_STATS_ENABLED": "0",
    # one line per repeated worker message instead of one per worker
    "RAY_DEDUP_LOGS": "1",
}
"""Environment set (where unset) before Ray starts; Ray's own processes and the tasks inherit it."""


LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
"""Ray's switch that keeps a node on 127.0.0.1 (named for the platforms where it is the default)."""


class ClusterError(FarmcoverError):
    """Ray is missing, or the cluster at an address cannot be reached or refuses this driver."""


@dataclass(frozen=True)
class Cluster:
    """The Ray instance this process is connected to.

    Attributes:
        address: ``HOST:PORT`` of the cluster's GCS (for a local instance, the one it chose on 127.0.0.1).
        started_here: True when :func:`connect` started the instance (and shuts it down on exit).
        num_cpus: CPUs the whole cluster offers to tasks.
    """

    address: str
    started_here: bool
    num_cpus: int


def require_ray() -> Any:
    """Import and return the ``ray`` module, or raise :class:`ClusterError` naming the extra to install."""
    try:
        import ray
    except ImportError as exc:
        raise ClusterError(f"--ray needs Ray, which is not installed: {RAY_EXTRA_HINT}") from exc
    return ray


def parse_address(address: str) -> tuple[str, int]:
    """``HOST:PORT`` (an IPv6 host in brackets) as ``(host, port)``; :class:`ClusterError` otherwise.

    >>> parse_address("10.0.0.5:6379")
    ('10.0.0.5', 6379)
    >>> parse_address("[::1]:6379")
    ('::1', 6379)
    """
    host, sep, port_text = address.rpartition(":")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not sep or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ClusterError(
            f"--address {address!r}: give 'auto' or HOST:PORT of a Ray head's GCS, e.g. 10.0.0.5:6379"
        )
    return host, int(port_text)


def probe(host: str, port: int, timeout_s: float = PROBE_TIMEOUT_S) -> None:
    """Open and close a TCP connection to ``host:port``; :class:`ClusterError` when nothing answers.

    ``ray.init`` retries an unreachable GCS for a minute or more before it gives up; this probe answers in
    at most ``timeout_s`` seconds.
    """
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ClusterError(
            f"--address {host}:{port}: no Ray cluster answers there ({reason}); start one with "
            f"'ray start --head --node-ip-address HOST --port {port}' or check the address and firewall"
        ) from exc


def _resolve_auto(ray: Any) -> str:
    """What ``auto`` means: ``RAY_ADDRESS``, else the cluster ``ray start`` left on this machine."""
    from ray._private.services import canonicalize_bootstrap_address

    try:
        resolved = canonicalize_bootstrap_address("auto")
    except (ConnectionError, ValueError) as exc:
        raise ClusterError(
            "--address auto: no running Ray cluster found on this machine (and RAY_ADDRESS is unset); "
            "start one with 'ray start --head', or leave --address out for a local instance"
        ) from exc
    if resolved is None:
        raise ClusterError("--address auto: no running Ray cluster found on this machine")
    return str(resolved)


def _quiet_env() -> None:
    for key, value in QUIET_ENV.items():
        os.environ.setdefault(key, value)


@contextlib.contextmanager
def _loopback_node(ray: Any) -> Iterator[None]:
    """Keep a new local node on 127.0.0.1 while it starts.

    Ray turns ``_node_ip_address="127.0.0.1"`` into the machine's network address and its servers then
    listen on every interface; with clusters switched off (the macOS default) the node's address stays
    loopback and the GCS, raylet and workers bind there. Restored afterwards, so a later join works.
    """
    import logging

    from ray._private import ray_constants

    saved_env, saved_flag = os.environ.get(LOOPBACK_ENV), ray_constants.ENABLE_RAY_CLUSTER
    # Ray 2.60 turns token authentication on for a new local instance and warns about it; the token it
    # writes (~/.ray/auth_token) is kept, the warning is not news for a private instance
    auth_log = logging.getLogger("ray._private.authentication.authentication_token_setup")
    saved_level = auth_log.level
    os.environ[LOOPBACK_ENV] = "0"  # read by Ray's own processes and the workers
    ray_constants.ENABLE_RAY_CLUSTER = False  # read by this process, which imported Ray already
    auth_log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        auth_log.setLevel(saved_level)
        ray_constants.ENABLE_RAY_CLUSTER = saved_flag
        if saved_env is None:
            os.environ.pop(LOOPBACK_ENV, None)
        else:
            os.environ[LOOPBACK_ENV] = saved_env


def _start_local(ray: Any, num_cpus: int | None) -> None:
    import logging

    if num_cpus is not None and num_cpus < 1:
        raise ClusterError(f"--num-cpus must be at least 1, got {num_cpus}")
    with _loopback_node(ray):
        # "local" always starts a new instance: None would join a cluster named by RAY_ADDRESS or one
        # left running by `ray start` on this machine
        ray.init(
            address="local",
            num_cpus=num_cpus,
            include_dashboard=False,
            _node_ip_address="127.0.0.1",
            logging_level=logging.WARNING,
            log_to_driver=False,
        )


def _token_mode_if_token(ray: Any) -> None:
    """Send this machine's Ray token when there is one and ``RAY_AUTH_MODE`` is unset.

    Ray 2.60 joins a cluster with token authentication off unless ``RAY_AUTH_MODE=token`` was set before
    Ray was imported, and a cluster started with a token then refuses the driver. A token in
    ``RAY_AUTH_TOKEN``, ``RAY_AUTH_TOKEN_PATH`` or ``~/.ray/auth_token`` turns the mode on (as
    ``ray start`` does); a cluster without authentication ignores it.
    """
    import logging

    from ray._private.authentication import authentication_token_setup as setup

    auth_log = logging.getLogger(setup.__name__)
    saved_level = auth_log.level
    auth_log.setLevel(logging.ERROR)  # its "token authentication is enabled" warning
    try:
        setup.maybe_enable_token_auth_if_token_available(warn_if_disabled=False)
    finally:
        auth_log.setLevel(saved_level)


def _join(ray: Any, address: str) -> None:
    import logging

    host, port = parse_address(address)
    probe(host, port)
    _token_mode_if_token(ray)
    try:
        ray.init(address=f"{host}:{port}", logging_level=logging.WARNING, log_to_driver=False)
    except (ConnectionError, RuntimeError, TimeoutError) as exc:
        if _refused_token(exc, ray):
            raise ClusterError(
                f"--address {address}: the cluster refused this machine's Ray token; copy the head "
                "node's ~/.ray/auth_token here or set RAY_AUTH_TOKEN (docs/distributed.md, Security)"
            ) from exc
        raise ClusterError(f"--address {address}: cannot join the Ray cluster: {_first_line(exc)}") from exc


def _refused_token(exc: BaseException, ray: Any) -> bool:
    """Whether a failed join was the cluster refusing the token (Ray wraps it in a RuntimeError's text)."""
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, ray.exceptions.AuthenticationError) or "InvalidAuthToken" in str(seen):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _gcs_address(ray: Any) -> str:
    try:
        return str(ray.get_runtime_context().gcs_address)
    except AttributeError:  # an older runtime context without it
        return str(ray.worker.global_worker.node.address)


@contextlib.contextmanager
def connect(address: str | None = None, *, num_cpus: int | None = None) -> Iterator[Cluster]:
    """Connect this process to Ray for the ``with`` block.

    Args:
        address: None for a local instance started here (bound to 127.0.0.1, no dashboard); ``"auto"`` for
            the cluster named by ``RAY_ADDRESS`` or started with ``ray start`` on this machine; ``HOST:PORT``
            for the GCS of a cluster's head node (``ray start --head --port PORT``).
        num_cpus: CPUs of the local instance (None: all of this machine's). A cluster's CPUs are set by
            ``ray start --num-cpus`` on each node, so the argument is ignored when joining one.

    Yields:
        The :class:`Cluster` connected to. If Ray was already initialised in this process (a test fixture,
        a notebook), that instance is used as it is and left running.

    Raises:
        ClusterError: Ray is not installed, the address is malformed or unreachable (within
            :data:`PROBE_TIMEOUT_S` seconds for ``HOST:PORT``), or the cluster refuses the connection.
    """
    _quiet_env()
    ray = require_ray()
    if ray.is_initialized():
        yield Cluster(_gcs_address(ray), started_here=False, num_cpus=_cluster_cpus(ray))
        return
    if address is None:
        _start_local(ray, num_cpus)
    else:
        _join(ray, _resolve_auto(ray) if address == "auto" else address)
    try:
        yield Cluster(_gcs_address(ray), started_here=address is None, num_cpus=_cluster_cpus(ray))
    finally:
        # a local instance stops here; for a joined cluster this only disconnects the driver
        ray.shutdown()


def _cluster_cpus(ray: Any) -> int:
    return int(ray.cluster_resources().get("CPU", 0))
