"""Run one student notebook in a process of its own, walled off from the grader.

:class:`NotebookProcess` (used by the class grader) starts
``python -m msslam_teach.classroom.sandbox setup CONFIG``, which prepares the
process *before* any student code exists in it and then replaces itself
with the ``run`` stage that executes the notebook:

1. **Namespaces** (``isolation="namespace"``, the default): the process
   ``unshare``\\ s a mount, PID, network, IPC and UTS namespace (and a user
   namespace when the grader is not root), forks, and becomes PID 1 of the
   new PID namespace. It mounts an empty, size-limited ``tmpfs`` as its new
   root and binds into it, read-only, only what Python needs: ``/usr``,
   ``/etc``, the interpreter's prefix, the virtual environment and the
   ``msslam_teach`` package folder. Nothing else of the host's file system
   exists in there: not the course repository (``solutions/``), not the
   autograder archive or the hidden tests (they live in the grader's
   temporary folder), not the gradebook or the feedback folder. It sees a
   fresh ``/proc`` with its own processes only and has no network.
   ``chroot`` moves it into that root; as root it then becomes ``nobody``;
   ``PR_SET_NO_NEW_PRIVS`` is set and, after ``exec``, it holds no
   capabilities. The notebook's working folder is ``/home/student`` on the
   ``tmpfs``: a cell that deletes everything there deletes its own copy.
2. **Limits** (both isolations): ``RLIMIT_AS`` (memory), ``RLIMIT_CPU``,
   ``RLIMIT_FSIZE``, ``RLIMIT_NOFILE``, ``RLIMIT_CORE`` 0, and as root
   ``RLIMIT_NPROC``. The grader enforces the wall-time limit by killing the
   whole process group; ``PR_SET_PDEATHSIG`` takes PID 1 (and with it every
   process of the namespace) down with it.
3. **The run stage** reads the notebook's code cells from the socket (the
   only channel to the grader), runs them one by one in an IPython shell
   like a kernel would (magics work, an exception in a cell is recorded and
   the next cell runs, ``sys.exit()`` in a cell is an error in that cell),
   with standard output and error going to ``/dev/null`` (50 MB of
   printing costs only the time to print it), then answers the grader's
   requests (:mod:`msslam_teach.classroom.wire`) until it is told to stop.

``isolation="process"`` skips step 1 for systems that refuse namespaces
(the notebook runs in an empty temporary folder, as ``nobody`` when the
grader is root, with the limits of step 2). It keeps student code out of
the grader's process, but the notebook can then read every file its user
can read; the grader warns when it is used.
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

NOBODY = 65534

CLONE_NEWNS = 0x00020000
CLONE_NEWUTS = 0x04000000
CLONE_NEWIPC = 0x08000000
CLONE_NEWUSER = 0x10000000
CLONE_NEWPID = 0x20000000
CLONE_NEWNET = 0x40000000

MS_RDONLY = 1
MS_NOSUID = 2
MS_NODEV = 4
MS_NOEXEC = 8
MS_REMOUNT = 32
MS_NOATIME = 1024
MS_NODIRATIME = 2048
MS_BIND = 4096
MS_REC = 16384
MS_PRIVATE = 1 << 18
MS_RELATIME = 1 << 21

PR_SET_PDEATHSIG = 1
PR_SET_NO_NEW_PRIVS = 38

ISOLATIONS = ("namespace", "process")

SANDBOX_ENV = {
    "PATH": "/usr/local/bin:/usr/bin:/bin",
    "HOME": "/home/student",
    "LANG": "C.UTF-8",
    "MPLBACKEND": "Agg",
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
    "IPYTHONDIR": "/tmp/ipython",
    "MPLCONFIGDIR": "/tmp/matplotlib",
    "TMPDIR": "/tmp",
}
"""The whole environment of the notebook's process (nothing of the grader's)."""


class SandboxUnavailable(RuntimeError):
    """This system refuses the namespaces ``isolation="namespace"`` needs."""


@dataclass(frozen=True)
class Limits:
    """What one notebook may use.

    Parameters
    ----------
    timeout : float
        Wall-time seconds for running the notebook's cells, and again for
        the tests' calls into it.
    memory_mb : int
        Address-space limit of the notebook's process (``RLIMIT_AS``).
    disk_mb : int
        Size of its ``tmpfs`` and largest file it may write (``RLIMIT_FSIZE``).
    isolation : str
        ``"namespace"`` (default) or ``"process"``.
    """

    timeout: float = 120.0
    memory_mb: int = 2048
    disk_mb: int = 256
    isolation: str = "namespace"

    def __post_init__(self):
        if not self.timeout > 0:
            raise ValueError(f"timeout must be > 0 seconds, got {self.timeout!r}")
        if int(self.memory_mb) < 256:
            raise ValueError(f"memory must be at least 256 MB (Python, NumPy and the library need it), got {self.memory_mb!r}")
        if int(self.disk_mb) < 16:
            raise ValueError(f"disk must be at least 16 MB, got {self.disk_mb!r}")
        if self.isolation not in ISOLATIONS:
            raise ValueError(f"isolation must be one of {', '.join(ISOLATIONS)}, got {self.isolation!r}")


def default_binds() -> list[str]:
    """Host folders the notebook sees (read-only): the interpreter, the environment, the library."""
    import msslam_teach

    paths = [sys.base_prefix, sys.prefix, str(Path(msslam_teach.__file__).resolve().parent)]
    out = []
    for p in paths:
        real = os.path.realpath(p)
        if os.path.isdir(real) and real not in out:
            out.append(real)
    return out


# ====================================================================== grader side


@dataclass
class RunReport:
    """What happened while the notebook's cells ran."""

    status: str = "ok"  # ok / timeout / crashed
    reason: str = ""
    cell: int | None = None  # index of the cell running when it stopped
    errors: list = field(default_factory=list)  # [(cell index, type, message)]
    seconds: float = 0.0


class NotebookProcess:
    """One student notebook running in its sandbox, seen from the grader.

    Parameters
    ----------
    limits : Limits
    binds : list of str, optional
        Host folders bound read-only into the sandbox (default :func:`default_binds`).
    """

    def __init__(self, limits: Limits, binds=None):
        self.limits = limits
        self.binds = list(default_binds() if binds is None else binds)
        self.proc = None
        self.channel = None
        self._tmp = None
        self._err = None

    # ------------------------------------------------------------------ start
    def start(self, notebook_name: str, cells, files=None, stub_grader: bool = True) -> RunReport:
        """Start the process and run ``cells`` (``[(index, source), ...]``); wait for the end or the limit.

        Parameters
        ----------
        notebook_name : str
            File name the notebook gets in its working folder.
        cells : list of (int, str)
            Code cells to run, with their index in the submitted notebook.
        files : dict, optional
            ``{file name: bytes}`` written into the working folder first
            (the notebook itself, support files of the exercise).
        stub_grader : bool
            Bind ``grader`` to an object that ignores every call (otter's
            own check cells are not run).
        """
        from msslam_teach.classroom import wire

        t0 = time.monotonic()
        report = RunReport()
        parent_sock, child_sock = wire.socketpair()
        self._tmp = tempfile.mkdtemp(prefix="msslam-nb-")
        os.chmod(self._tmp, 0o755)
        root = os.geteuid() == 0
        workdir = self._tmp
        if self.limits.isolation == "process":  # nested, so the folder above it is still the grader's own
            workdir = os.path.join(self._tmp, "home", "student")
            os.makedirs(workdir)
            if root:
                os.chown(workdir, NOBODY, NOBODY)
        config = {
            "fd": child_sock.fileno(),
            "parent": os.getpid(),
            "isolation": self.limits.isolation,
            "mount_point": self._tmp,
            "workdir": workdir,
            "binds": self.binds,
            "memory_mb": int(self.limits.memory_mb),
            "disk_mb": int(self.limits.disk_mb),
            "cpu_seconds": int(self.limits.timeout * 2 + 30),
            "python": sys.executable,
        }
        self._err = tempfile.TemporaryFile(prefix="msslam-nb-err-")
        self.proc = subprocess.Popen(
            [sys.executable, "-I", "-B", "-m", "msslam_teach.classroom.sandbox", "setup", json.dumps(config)],
            pass_fds=(child_sock.fileno(),),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._err,
            cwd=self._tmp,
            env=dict(SANDBOX_ENV),
            start_new_session=True,
        )
        child_sock.close()
        self.channel = wire.Channel(parent_sock, "grader", may_export=wire.grader_may_export)
        chan = self.channel
        payload_files = {name: data for name, data in (files or {}).items()}
        names = list(payload_files)
        message = {
            "op": "start",
            "notebook": notebook_name,
            "cells": [[int(i), str(src)] for i, src in cells],
            "files": names,
            "stub_grader": bool(stub_grader),
        }
        chan.deadline = time.monotonic() + self.limits.timeout
        try:
            chan.send(message, [payload_files[n] for n in names])
            while True:
                msg, _ = chan.recv()
                ev = msg.get("ev")
                if ev == "cell" and type(msg.get("i")) is int:
                    report.cell = msg["i"]
                elif ev == "error" and type(msg.get("i")) is int:
                    report.errors.append((msg["i"], str(msg.get("type", ""))[:80], str(msg.get("message", ""))[:300]))
                elif ev == "ready":
                    report.cell = None
                    break
                else:
                    raise wire.WireError("unexpected message while the notebook ran")
        except wire.ChannelTimeout:
            report.status = "timeout"
            report.reason = f"the notebook ran past the {self.limits.timeout:g} s limit"
            self.kill()
        except wire.ChannelClosed:
            code = self._exit_code()
            setup_error = self._stderr_tail() if report.cell is None and not report.errors else ""
            if setup_error and "SANDBOX-SETUP:" in setup_error:
                self.kill()
                raise SandboxUnavailable(setup_error.split("SANDBOX-SETUP:", 1)[1].strip().splitlines()[0]) from None
            report.status = "crashed"
            report.reason = f"the notebook's process ended before its last cell finished ({describe_exit(code, self.limits)})"
            if report.cell is None and setup_error:
                report.reason += f"; it printed: {setup_error.strip().splitlines()[-1][:200]}"
            self.kill()
        except wire.WireError as exc:
            report.status = "crashed"
            report.reason = f"the notebook's process sent a malformed message ({exc})"
            self.kill()
        report.seconds = time.monotonic() - t0
        return report

    def names(self, wanted, timeout: float | None = None) -> dict:
        """Read ``wanted`` names from the notebook's namespace (plain values or handles)."""
        if timeout is not None:
            self.channel.deadline = time.monotonic() + timeout
        out = self.channel.request({"op": "names", "names": list(wanted)})
        if type(out) is not dict:
            from msslam_teach.classroom.wire import WireError

            raise WireError("the notebook answered a names request with something else")
        return {k: v for k, v in out.items() if type(k) is str}

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None and self.channel is not None and not self.channel.closed

    def _exit_code(self):
        try:
            return self.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            return None

    def _stderr_tail(self) -> str:
        if self._err is None:
            return ""
        try:
            self._err.seek(0, os.SEEK_END)
            size = self._err.tell()
            self._err.seek(max(0, size - 4000))
            return self._err.read().decode("utf-8", "replace")
        except (OSError, ValueError):
            return ""

    def kill(self):
        """Stop the notebook's process (and every process it started) and clean up."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass

    def close(self):
        """Say bye, stop the process, remove its folder."""
        if self.channel is not None and not self.channel.closed:
            try:
                self.channel.send({"op": "bye"})
            except Exception:  # the process may be gone already
                pass
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.wait(timeout=0.5)
            except subprocess.TimeoutExpired:
                pass
        self.kill()
        if self.channel is not None:
            try:
                self.channel.sock.close()
            except OSError:
                pass
        if self._err is not None:
            self._err.close()
            self._err = None
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def describe_exit(code, limits: Limits) -> str:
    """Words for the exit status of the sandbox's first process."""
    if code is None:
        return "it did not exit"
    if code < 0:
        code = 128 - code
    if code > 128:
        sig = code - 128
        if sig == signal.SIGXCPU:
            return "it used up its CPU time"
        if sig == signal.SIGXFSZ:
            return f"it wrote a file larger than {limits.disk_mb} MB"
        if sig == signal.SIGKILL:
            return "it was killed (signal 9)"
        if sig == signal.SIGSEGV:
            return "it crashed (segmentation fault)"
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        return f"it was stopped by {name}"
    return f"exit status {code}: a cell called os._exit or the interpreter died"


# ====================================================================== sandbox side: setup


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _check(ret, what):
    if ret != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"{what}: {os.strerror(err)}")


def _mount(libc, source, target, fstype, flags, data=None):
    _check(
        libc.mount(
            None if source is None else source.encode(),
            target.encode(),
            None if fstype is None else fstype.encode(),
            ctypes.c_ulong(flags),
            None if data is None else data.encode(),
        ),
        f"mount {source} on {target}",
    )


def _locked_flags(path) -> int:
    """Mount flags of ``path``'s mount that a bind of it must keep."""
    f = os.statvfs(path).f_flag
    out = 0
    for st, ms in (
        (os.ST_NOSUID, MS_NOSUID),
        (os.ST_NODEV, MS_NODEV),
        (os.ST_NOEXEC, MS_NOEXEC),
        (getattr(os, "ST_NOATIME", 1024), MS_NOATIME),
        (getattr(os, "ST_NODIRATIME", 2048), MS_NODIRATIME),
        (getattr(os, "ST_RELATIME", 4096), MS_RELATIME),
    ):
        if f & st:
            out |= ms
    return out


def _bind(libc, source, target, writable=False):
    _mount(libc, source, target, None, MS_BIND | MS_REC)
    flags = MS_BIND | MS_REMOUNT | MS_NOSUID | _locked_flags(source)
    if not writable:
        flags |= MS_RDONLY
    _mount(libc, None, target, None, flags)


def _write(path, text):
    with open(path, "w") as f:
        f.write(text)


def _build_root(libc, config, uid, gid):
    """Mount the sandbox's root file system at the mount point (inside the new mount namespace)."""
    m = config["mount_point"]
    _mount(libc, None, "/", None, MS_REC | MS_PRIVATE)
    _mount(libc, "tmpfs", m, "tmpfs", MS_NOSUID | MS_NODEV, f"size={int(config['disk_mb'])}m,mode=0755")
    sources = []
    for top in ("usr", "etc", "bin", "sbin", "lib", "lib32", "lib64", "libx32"):
        host = "/" + top
        if os.path.islink(host):
            os.symlink(os.readlink(host), os.path.join(m, top))
        elif os.path.isdir(host):
            sources.append(host)
    for path in config["binds"]:
        sources.append(os.path.realpath(path))
    done = []
    for src in sources:
        if any(src == d or src.startswith(d.rstrip("/") + "/") for d in done):
            continue
        target = m + src
        os.makedirs(target, exist_ok=True)
        _bind(libc, src, target)
        done.append(src)
    dev = os.path.join(m, "dev")
    os.makedirs(dev, exist_ok=True)
    for node in ("null", "zero", "full", "random", "urandom"):
        target = os.path.join(dev, node)
        open(target, "w").close()
        _bind(libc, "/dev/" + node, target, writable=True)
    for name, to in (("fd", "/proc/self/fd"), ("stdin", "/proc/self/fd/0"), ("stdout", "/proc/self/fd/1"), ("stderr", "/proc/self/fd/2")):
        os.symlink(to, os.path.join(dev, name))
    shm = os.path.join(dev, "shm")
    os.makedirs(shm)
    _mount(libc, "tmpfs", shm, "tmpfs", MS_NOSUID | MS_NODEV, "size=64m,mode=1777")
    proc = os.path.join(m, "proc")
    os.makedirs(proc)
    try:
        _mount(libc, "proc", proc, "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC)
    except OSError:
        pass  # some systems refuse a fresh /proc in a user namespace; Python runs without one
    tmp = os.path.join(m, "tmp")
    os.makedirs(tmp)
    os.chmod(tmp, 0o1777)
    home = os.path.join(m, "home", "student")
    os.makedirs(home)
    os.chown(home, uid, gid)
    os.chdir(m)
    os.chroot(".")
    os.chdir("/home/student")


def _set_limits(config, root: bool):
    mem = int(config["memory_mb"]) << 20
    resource.setrlimit(resource.RLIMIT_AS, (mem, mem))
    cpu = int(config["cpu_seconds"])
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 5))
    disk = int(config["disk_mb"]) << 20
    resource.setrlimit(resource.RLIMIT_FSIZE, (disk, disk))
    resource.setrlimit(resource.RLIMIT_NOFILE, (256, 256))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    if root:
        resource.setrlimit(resource.RLIMIT_NPROC, (256, 256))


def _setup(config) -> None:
    libc = _libc()
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != config["parent"]:
        os._exit(1)  # the grader is gone already
    fd = int(config["fd"])
    root = os.geteuid() == 0
    uid, gid = (NOBODY, NOBODY) if root else (os.getuid(), os.getgid())
    if config["isolation"] == "namespace":
        flags = CLONE_NEWNS | CLONE_NEWPID | CLONE_NEWNET | CLONE_NEWIPC | CLONE_NEWUTS
        if not root:
            flags |= CLONE_NEWUSER
        try:
            _check(libc.unshare(flags), "unshare")
            if not root:
                _write("/proc/self/setgroups", "deny")
                _write("/proc/self/uid_map", f"{uid} {uid} 1")
                _write("/proc/self/gid_map", f"{gid} {gid} 1")
        except OSError as exc:
            _setup_failed(
                f"this system refuses the namespaces the sandbox needs ({exc.strerror or exc}); "
                "grade with --isolation process, or allow unprivileged user namespaces"
            )
        pid = os.fork()
        if pid:  # the outer process: wait for PID 1 of the namespace, report how it ended
            os.close(fd)
            while True:
                try:
                    _, status = os.waitpid(pid, 0)
                    break
                except ChildProcessError:
                    os._exit(1)
                except InterruptedError:
                    continue
            if os.WIFSIGNALED(status):
                os._exit(128 + os.WTERMSIG(status))
            os._exit(os.WEXITSTATUS(status))
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        try:
            _build_root(libc, config, uid, gid)
            try:
                libc.sethostname(b"sandbox", 7)
            except Exception:  # cosmetic
                pass
        except OSError as exc:
            _setup_failed(f"could not build the sandbox's file system ({exc})")
    else:
        os.chdir(config["workdir"])
    if root:
        os.setgroups([])
        os.setresgid(NOBODY, NOBODY, NOBODY)
        os.setresuid(NOBODY, NOBODY, NOBODY)
    _check(libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "prctl(PR_SET_NO_NEW_PRIVS)")
    _set_limits(config, root)
    os.set_inheritable(fd, True)
    os.closerange(3, fd)
    os.closerange(fd + 1, 1024)
    env = dict(SANDBOX_ENV)
    if config["isolation"] == "process":  # no private /tmp: keep everything in the working folder
        here = os.getcwd()
        env.update(HOME=here, IPYTHONDIR=os.path.join(here, ".ipython"), MPLCONFIGDIR=os.path.join(here, ".matplotlib"), TMPDIR=here)
    python = config["python"]
    try:
        os.execve(python, [python, "-I", "-B", "-m", "msslam_teach.classroom.sandbox", "run", str(fd)], env)
    except OSError as exc:
        who = "nobody" if root else "the grading user"
        _setup_failed(
            f"could not start {python} as {who} in the sandbox ({exc.strerror or exc}); install Python and the environment where that user can read them"
        )


def _setup_failed(message: str):
    sys.stderr.write(f"SANDBOX-SETUP: {message}\n")
    sys.stderr.flush()
    os._exit(3)


# ====================================================================== sandbox side: run


class _GraderStub:
    """Stands in for otter's ``grader`` object: every method does nothing."""

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return lambda *args, **kwargs: None

    def __repr__(self):
        return "<grader: checks run when the notebook is graded>"


def _make_shell():
    from IPython.core.interactiveshell import InteractiveShell
    from traitlets.config import Config

    class GradingShell(InteractiveShell):
        """An IPython shell that runs cells as a kernel would, with no front end."""

        def enable_gui(self, gui=None):  # %matplotlib inline: nothing to show
            return None

        def ask_exit(self):  # exit() in a cell: like a kernel, keep going
            self.exit_now = False

    cfg = Config()
    cfg.HistoryManager.enabled = False
    cfg.InteractiveShell.colors = "nocolor"
    return GradingShell.instance(config=cfg)


def _run(fd: int) -> None:
    import socket

    from msslam_teach.classroom import wire

    sock = socket.socket(fileno=fd)
    chan = wire.Channel(sock, "notebook")
    devnull = os.open(os.devnull, os.O_RDWR)
    os.dup2(devnull, 0)
    msg, bufs = chan.recv()
    if msg.get("op") != "start":
        return
    for name, data in zip(msg.get("files", []), bufs):
        name = os.path.basename(str(name))
        if name and not name.startswith("."):
            with open(name, "wb") as f:
                f.write(data)
    shell = _make_shell()
    if msg.get("stub_grader"):
        shell.user_ns["grader"] = _GraderStub()
    chan.names = shell.user_ns
    sys.stdout.flush()
    sys.stderr.flush()
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    for index, source in msg.get("cells", []):
        chan.send({"ev": "cell", "i": int(index)})
        try:
            result = shell.run_cell(source, store_history=False)
            err = result.error_before_exec or result.error_in_exec
        except BaseException as exc:  # noqa: BLE001 - whatever a cell throws, record it and go on
            err = exc
        if err is not None:
            chan.send({"ev": "error", "i": int(index), "type": type(err).__name__, "message": wire._message(err)[:300]})
    chan.send({"ev": "ready"})
    chan.serve_forever()


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 2 and argv[0] == "setup":
        _setup(json.loads(argv[1]))
        return 1  # execve does not return
    if len(argv) == 2 and argv[0] == "run":
        _run(int(argv[1]))
        os._exit(0)
    sys.stderr.write("usage: python -m msslam_teach.classroom.sandbox setup CONFIG | run FD (started by the class grader)\n")
    return 2


if __name__ == "__main__":
    sys.exit(main())
