"""How a student's notebook is run contained: a throwaway copy, bubblewrap, resource limits.

A :class:`Sandbox` starts one process (the kernel side, :mod:`rbsl_lab.exercises.kernel`) for
one student, in a fresh copy of that student's folder, and ends everything it started when it
is closed. On Linux with bubblewrap (``bwrap``) the process runs

- in new user, pid, network, IPC, UTS and cgroup namespaces (``--unshare-all``), so it sees only
  its own processes and has no network at all (not even the grader's loopback);
- as user ``nobody`` (uid 65534) inside its user namespace, with every capability dropped (when
  the grader runs as root, that uid maps to root outside: the binds below, all read-only but
  the copy, are what keeps it in; without root it maps to the grader's own user);
- with two exchange folders outside the copy: ``/grader/in`` (read-only: the cases' inputs) and
  ``/grader/out`` (what the functions return);
- on a root made of read-only binds of the system folders (``/usr``, ``/bin``, ``/lib*``; not
  ``/etc``), the Python installation, the venv and
  the package's own data (``rbsl_lab/``, ``datasets/``, ``results/``, ``notebooks/agents``), the
  student's copy bound read-write at ``/student`` and a tmpfs ``/tmp``: no other folder of the
  machine (other students, the instructor's home, the reference notebooks) exists in it;
- with a cleaned environment (none of the instructor's variables), ``--new-session`` (no
  terminal to inject keystrokes into), ``--die-with-parent``;
- under resource limits: CPU seconds, address space, file size, number of processes.

Closing the sandbox kills its process group; with a pid namespace, the kernel kills every
process that was started inside, daemonised or not. Without bubblewrap (``sandboxed=False``)
only the copy, the session, the environment and the limits apply: the notebook can read and
write whatever the grader's user can, and a process that leaves its session can outlive it.
"""

from __future__ import annotations

import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from rbsl_lab.errors import RbslError

INSTALL_HINT = "apt-get install bubblewrap"
NOBODY = 65534
INSIDE = "/student"  # where the copy is seen in the sandbox
INPUTS = "/grader/in"  # the cases' inputs, written by the grader (read-only inside)
OUTPUTS = "/grader/out"  # what the functions return, written inside, read by the grader


class SandboxUnavailable(RbslError, RuntimeError):
    """No sandbox can be made here (bubblewrap missing or refused by the kernel)."""


@dataclass(frozen=True)
class Limits:
    """Resource limits of one sandbox (each process in it; set with ``setrlimit``).

    Attributes:
        cpu_s: CPU seconds per process (``RLIMIT_CPU``).
        memory_bytes: Address space per process (``RLIMIT_AS``).
        file_bytes: Largest file a process may write (``RLIMIT_FSIZE``).
        processes: Processes and threads beyond those the sandbox's user already runs
            (``RLIMIT_NPROC`` counts per user).
    """

    cpu_s: int = 600
    memory_bytes: int = 4 << 30
    file_bytes: int = 64 << 20
    processes: int = 512


def bwrap_path() -> str | None:
    """The ``bwrap`` executable, or None."""
    return shutil.which("bwrap")


def _user_processes(uid: int) -> int:
    """How many tasks (processes and threads) ``uid`` runs now (what ``RLIMIT_NPROC`` counts)."""
    count = 0
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            if os.stat(entry.path).st_uid == uid:
                count += len(os.listdir(os.path.join(entry.path, "task")))
        except OSError:
            continue
    return count


def probe() -> str:
    """Check that bubblewrap runs here; the reason it does not, or ``""``."""
    exe = bwrap_path()
    if exe is None:
        return f"bubblewrap (bwrap) is not installed; install it with `{INSTALL_HINT}`"
    try:
        done = subprocess.run(
            [exe, "--ro-bind", "/", "/", "--unshare-all", "--uid", str(NOBODY), "--gid", str(NOBODY), "true"],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError) as exc:
        return f"bubblewrap does not start ({type(exc).__name__}: {exc})"
    if done.returncode != 0:
        first = (done.stderr.strip().splitlines() or ["no message"])[0]
        return f"bubblewrap does not work here ({first})"
    return ""


def _package_binds() -> list[Path]:
    """The read-only folders of the package and its shipped data that notebooks read."""
    import rbsl_lab

    pkg = Path(rbsl_lab.__file__).resolve().parent
    root = pkg.parent
    found = [pkg]
    for rel in ("datasets", "results", "notebooks/agents", "notebooks/results"):
        if (root / rel).is_dir():
            found.append(root / rel)
    return found


def _system_binds() -> list[Path]:
    """System folders and the Python installation (read-only in the sandbox)."""
    paths = [Path(p) for p in ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64")]
    paths += [Path(sys.base_prefix).resolve(), Path(sys.prefix).resolve()]
    # The interpreter of a venv is a link into the base installation: bind where it leads too.
    paths.append(Path(sys.executable).resolve().parent.parent)
    unique: list[Path] = []
    for p in paths:
        if p.exists() and not any(p == q or q in p.parents for q in unique):
            unique = [q for q in unique if p not in q.parents] + [p]
    return unique


def clean_env(fast: bool, extra: dict[str, str] | None = None) -> dict[str, str]:
    """The kernel's whole environment: nothing of the grader's but what the notebooks need."""
    venv_bin = str(Path(sys.executable).parent)
    env = {
        "PATH": f"{venv_bin}:/usr/local/bin:/usr/bin:/bin",
        "HOME": "/tmp",
        "LANG": "C.UTF-8",
        "TMPDIR": "/tmp",
        "MPLBACKEND": "Agg",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "RBSL_LAB_NO_WIDGETS": "1",
        "PYTHONDONTWRITEBYTECODE": "1",
    }
    if fast:
        env["RBSL_LAB_FAST"] = "1"
    for key in ("MUJOCO_GL",):
        if key in os.environ:
            env[key] = os.environ[key]
    env.update(extra or {})
    return env


class Sandbox:
    """One student's contained process: a copy of their folder, the kernel side started in it.

    Args:
        folder: The student's folder (copied; never written).
        command: The program and its arguments, as run inside (``sys.executable`` works).
        sandboxed: Use bubblewrap (refused with :class:`SandboxUnavailable` where it cannot be had).
        fast: Set ``RBSL_LAB_FAST=1``.
        limits: Resource limits.
    """

    def __init__(
        self,
        folder: Path | None,
        command: list[str],
        sandboxed: bool = True,
        fast: bool = True,
        limits: Limits | None = None,
    ) -> None:
        self.sandboxed = sandboxed
        self.limits = limits or Limits()
        self._base = Path(tempfile.mkdtemp(prefix="rbsl-grade-"))
        self.copy = self._base / "student"
        if folder is not None:
            shutil.copytree(folder, self.copy, symlinks=True)  # links stay links: never followed here
        else:
            self.copy.mkdir()
        # Exchange folders outside the copy: the notebook cannot swap them for links (their
        # mount points are fixed), it can only add files to ``outputs``.
        self.inputs = self._base / "in"
        self.outputs = self._base / "out"
        self.inputs.mkdir()
        self.outputs.mkdir()
        self.inputs_inside = INPUTS if sandboxed else str(self.inputs)
        self.outputs_inside = OUTPUTS if sandboxed else str(self.outputs)
        self.inside = INSIDE if sandboxed else str(self.copy)
        env = clean_env(fast)
        if sandboxed:
            exe = bwrap_path()
            if exe is None:
                self.close()
                raise SandboxUnavailable(f"bubblewrap (bwrap) is not installed; install it with `{INSTALL_HINT}`")
            argv = [exe, "--unshare-all", "--uid", str(NOBODY), "--gid", str(NOBODY)]
            argv += ["--die-with-parent", "--new-session", "--clearenv"]
            # The tmpfs /tmp first, the read-only binds over it: a checkout or venv that lives
            # under /tmp (a CI clone, say) must stay visible inside.
            argv += ["--proc", "/proc", "--dev", "/dev", "--tmpfs", "/tmp"]
            for p in _system_binds() + _package_binds():
                argv += ["--ro-bind", str(p), str(p)]
            argv += ["--bind", str(self.copy), INSIDE]
            argv += ["--ro-bind", str(self.inputs), INPUTS, "--bind", str(self.outputs), OUTPUTS]
            argv += ["--remount-ro", "/", "--chdir", INSIDE]
            for key, value in env.items():
                argv += ["--setenv", key, value]
            argv += ["--", *command]
            popen_env: dict[str, str] | None = {"PATH": os.environ.get("PATH", "/usr/bin:/bin")}
            cwd = str(self._base)
        else:
            argv = list(command)
            popen_env = env
            cwd = str(self.copy)
        nproc_base = _user_processes(os.getuid())
        lim = self.limits

        def _limit() -> None:  # runs in the child between fork and exec
            resource.setrlimit(resource.RLIMIT_CPU, (lim.cpu_s, lim.cpu_s))
            resource.setrlimit(resource.RLIMIT_AS, (lim.memory_bytes, lim.memory_bytes))
            resource.setrlimit(resource.RLIMIT_FSIZE, (lim.file_bytes, lim.file_bytes))
            n = nproc_base + lim.processes
            resource.setrlimit(resource.RLIMIT_NPROC, (n, n))
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

        self.proc = subprocess.Popen(
            argv,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            cwd=cwd,
            env=popen_env,
            start_new_session=True,
            preexec_fn=_limit,
        )

    def close(self) -> None:
        """Kill everything the sandbox started and delete the copy."""
        proc = getattr(self, "proc", None)
        if proc is not None:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            for stream in (proc.stdin, proc.stdout):
                try:
                    if stream is not None:
                        stream.close()
                except OSError:
                    pass
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
        shutil.rmtree(self._base, ignore_errors=True)

    def __enter__(self) -> Sandbox:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
