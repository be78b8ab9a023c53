"""Isolated ROS 2 environments and managed node processes (no rclpy import).

Every ROS process this project starts (tests, scenarios, benchmarks) runs with DDS on
loopback and a ROS_DOMAIN_ID of its own. Domain ids are leased through lock files so
that parallel runs on one machine never hear each other, and released when the lease
ends or its owner dies.
"""

import errno
import os
import signal
import subprocess
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

LEASE_DIR = Path(tempfile.gettempdir()) / 'hylos_ros_domains'
DOMAIN_RANGE = range(1, 101)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError as error:
        return error.errno == errno.EPERM
    return True


@dataclass
class DomainLease:
    """A ROS_DOMAIN_ID held by this process until :meth:`release`."""

    domain_id: int
    path: Path

    def release(self) -> None:
        self.path.unlink(missing_ok=True)

    def __enter__(self) -> 'DomainLease':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def lease_domain_id(start: int | None = None) -> DomainLease:
    """Take the first free domain id, scanning from a pid-dependent start."""
    LEASE_DIR.mkdir(parents=True, exist_ok=True)
    first = (os.getpid() * 7 if start is None else start) % len(DOMAIN_RANGE)
    for offset in range(len(DOMAIN_RANGE)):
        domain_id = DOMAIN_RANGE[(first + offset) % len(DOMAIN_RANGE)]
        path = LEASE_DIR / f'{domain_id}.lock'
        for _ in range(2):
            try:
                fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    owner = int(path.read_text() or '0')
                except (OSError, ValueError):
                    owner = 0
                if owner and _alive(owner):
                    break
                path.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, 'w') as stream:
                stream.write(str(os.getpid()))
            return DomainLease(domain_id, path)
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {DOMAIN_RANGE}')


def ros_environment(domain_id: int, log_dir: str | Path | None = None,
                    base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of a child ROS process: loopback DDS, its domain, its log folder."""
    env = dict(os.environ if base is None else base)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env['PYTHONUNBUFFERED'] = '1'
    if log_dir is not None:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        env['ROS_LOG_DIR'] = str(log_dir)
    return env


def executable(package: str, name: str) -> Path:
    """Path of an installed console script, as `ros2 run <package> <name>` resolves it."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise FileNotFoundError(f'package {package!r} is not installed') from None
    path = prefix / 'lib' / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'no executable {name!r} in package {package!r} ({path})')
    return path


@dataclass
class NodeProcess:
    """One child process in a process group of its own, stopped by pid, never by name."""

    name: str
    argv: Sequence[str]
    env: Mapping[str, str]
    log_path: Path | None = None
    popen: subprocess.Popen | None = field(default=None, init=False, repr=False)

    def start(self) -> 'NodeProcess':
        out = open(self.log_path, 'wb') if self.log_path else subprocess.DEVNULL
        try:
            self.popen = subprocess.Popen(
                list(self.argv), env=dict(self.env), stdout=out, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, start_new_session=True)
        finally:
            if self.log_path:
                out.close()
        return self

    @property
    def running(self) -> bool:
        return self.popen is not None and self.popen.poll() is None

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL to the group, each after a bounded wait."""
        return stop_all([self], timeout)[0]

    def log_tail(self, lines: int = 20) -> str:
        if not self.log_path or not Path(self.log_path).exists():
            return ''
        return '\n'.join(Path(self.log_path).read_text(errors='replace').splitlines()[-lines:])


def stop_all(processes: Sequence[NodeProcess], timeout: float = 5.0) -> list[int | None]:
    """Stop ``processes`` together, so that their teardowns overlap: SIGINT to every
    process group, then SIGTERM, then SIGKILL to those still running, each after a
    bounded wait (``timeout`` s for SIGINT, 2 s each after). The exit codes."""
    live = [p for p in processes if p.popen is not None]
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        live = [p for p in live if p.popen.poll() is None]
        if not live:
            break
        for process in live:
            try:
                os.killpg(process.popen.pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        for process in live:
            try:
                process.popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    return [p.popen.poll() if p.popen is not None else None for p in processes]


def node_process(package: str, name: str, env: Mapping[str, str], args: Sequence[str] = (),
                 log_path: Path | None = None) -> NodeProcess:
    """An installed executable, ready to start, with its ``--ros-args``."""
    return NodeProcess(name, [str(executable(package, name)), *args], env, log_path)


def wait_until(predicate, timeout: float, period: float = 0.01) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` seconds pass (wall time)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(period)
    return bool(predicate())
