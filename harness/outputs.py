"""Output folders the harness owns: checked before the work, replaced as a whole, never anyone else's.

A command that writes a set of files (``run``'s trajectory/summary/events, ``sweep``'s tables,
``report``'s page and CSVs) writes them into one folder, its *output set*.  The rules:

* **Ownership.** The folder carries a marker file, :data:`MARKER` (a small manifest: which command
  wrote it, when, which files).  A set replaces only a missing or empty folder, one that carries the
  marker, or one written by an earlier version of the harness (nothing in it but that command's own
  file names).  Anything else (a folder with foreign files, the working directory or one of its
  parents, a regular file, a symbolic link) is refused by :func:`check_target` before any work, with
  one line, and nothing is touched.
* **Whole sets.** :func:`write_set` writes the new set into a temporary sibling folder
  ``.NAME.harness-tmp-PID-XXXX`` and swaps it in with one ``renameat2(RENAME_EXCHANGE)`` (Linux),
  then removes the old set; where the exchange is not available the old set is renamed aside first
  and restored by the next writer if a crash left no set.  A kill at any instant leaves the old
  complete set or the new complete set.
* **Folders that cannot be replaced.** An existing folder that cannot be renamed (a mount point,
  e.g. a container's volume: ``Device or resource busy``; one whose parent we may not write) is
  written into instead (:func:`_write_into`): the set is written into a temporary folder inside it,
  then moved in name by name, the marker last, so a folder with the marker always holds a whole
  set; a kill in between leaves a partial set without the marker, which the next writer of the
  same command replaces.  The ownership rule is the same: such a folder must be empty or ours.
* **One writer at a time.** The swap runs under an advisory lock on the parent folder; a second
  writer waits up to ``$HARNESS_LOCK_WAIT`` seconds (default 30), then stops with one line naming
  the holder's pid.
* **Clean-up.** The temporary folder is removed on any exception, SIGINT and SIGTERM; temporary
  siblings left by a killed process (its pid gone, or older than a day) are removed by the next
  writer of the same target.
* Files are created 0666 and folders 0777, less the umask (0644/0755 with the usual umask).

Writing errors (a full disk, EIO) raise :class:`OutputError` naming the path and the cause; the
previous set is left as it was.
"""
from __future__ import annotations

import ctypes
import errno
import json
import math
import os
import re
import shutil
import time
from pathlib import Path
from typing import Callable

from .errors import InputError, OutputError  # noqa: F401 (harness.outputs.OutputError)

#: the ownership marker inside every output set
MARKER = ".harness-output.json"

#: an output set's temporary siblings: ``.NAME.harness-tmp-PID-TOKEN`` (new set being written) and
#: ``.NAME.harness-old-PID-TOKEN`` (old set renamed aside)
_SIBLING = r"\.{name}\.harness-(tmp|old)-(\d+)-[0-9a-f]+"
#: temporaries of earlier versions: ``.NAME.XXXXXXXX.tmp`` folders and ``.NAME.old-PID``
_LEGACY_SIBLING = r"\.{name}\.(?:[\w-]+\.tmp|old-(\d+))"
_STALE_AGE_S = 86400.0




def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


def file_mode() -> int:
    """Mode of a new file: 0666 less the umask."""
    return 0o666 & ~_umask()


def fault_point(name: str):
    """Test hook: with ``HARNESS_FAULT_PAUSE=NAME`` the process announces that it reached point NAME
    (a line ``fault-point NAME PID`` appended to ``$HARNESS_FAULT_FILE`` or printed on stderr) and
    sleeps, so that a test can send a signal at exactly that instant."""
    want = os.environ.get("HARNESS_FAULT_PAUSE")
    if not want or name not in want.split(","):
        return
    line = f"fault-point {name} {os.getpid()}\n"
    target = os.environ.get("HARNESS_FAULT_FILE")
    if target:
        with open(target, "a") as fh:
            fh.write(line)
    else:
        os.write(2, line.encode())
    time.sleep(float(os.environ.get("HARNESS_FAULT_SLEEP", "60")))



# --- checks before the work -----------------------------------------------------------------------
def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return 255


def _foreign(entries: list[str], files) -> list[str]:
    """The entries an earlier version of the command did not write: neither one of its ``files``
    nor one of its hidden temporaries (``.NAME.XXXX.tmp``)."""
    return sorted(e for e in entries if e != MARKER and e not in files
                  and not (e.startswith(".") and e.endswith(".tmp")))


def _owned(folder: Path, files, kind: str | None) -> tuple[bool, list[str]]:
    """``(ours, what is in the way)`` of an existing folder: foreign entries, or the set of
    another command (``run``'s files are not replaced by a ``report``)."""
    entries = os.listdir(folder)
    if MARKER in entries:
        try:
            info = json.loads((folder / MARKER).read_text(encoding="utf-8"))
            if isinstance(info, dict) and info.get("written_by") == "harness":
                other = info.get("command")
                if kind is None or other == kind:
                    return True, []
                return False, [f"the output of `{other}`"]
        except (OSError, ValueError):
            pass
    bad = _foreign(entries, files)
    return not bad, bad


def check_target(out, option: str = "--out", files=(), kind: str | None = None) -> Path:
    """Validate an output set's folder before any work; return it as an absolute path.

    ``files``: the top-level names the command writes, so that a folder without a marker that holds
    nothing else is taken as the set of an earlier version.  ``kind``: the command; a set another
    command wrote is not replaced.  Raises :class:`InputError` (one line) when the folder cannot or
    must not be replaced.
    """
    files = frozenset(files)
    text = "" if out is None else str(out)
    if not text.strip():
        raise InputError(f"{option} {text!r} is empty: name a new or empty folder, or one the harness "
                         f"wrote")
    path = Path(os.path.abspath(os.path.expanduser(text)))
    cwd = Path(os.getcwd())
    if path == cwd or path in cwd.parents:
        raise InputError(f"{option} {text}: is the working directory or one of its parents; the set "
                         f"replaces its folder as a whole: name a subfolder, e.g. {option} reports")
    # the nearest existing ancestor must be a folder we can write into (or the folder itself, when
    # it cannot be replaced and is written into)
    anc = path.parent
    while not anc.exists() and not anc.is_symlink():
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"{option} {text}: {anc} is a file, not a folder")
    limit = _name_max(anc)
    for part in path.relative_to(anc).parts:
        room = limit - len(".harness-tmp-0000000000-00000000..")
        if len(part.encode()) > room:
            raise InputError(f"{option} {text}: the name {part[:24]}... is {len(part.encode())} "
                             f"bytes long; at most {room} here")
    place = path if fixed_folder(path) else anc
    if not os.access(place, os.W_OK | os.X_OK):
        raise InputError(f"{option} {text}: {place} is not writable")
    if path.is_symlink():
        raise InputError(f"{option} {text}: is a symbolic link; name the folder itself "
                         f"({os.path.realpath(path)})")
    if path.exists():
        if not path.is_dir():
            raise InputError(f"{option} {text}: is a file, not a folder; name a new folder (the "
                             f"harness never replaces a file it did not write)")
        try:
            ours, bad = _owned(path, files, kind)
        except OSError as exc:
            raise InputError(f"{option} {text}: cannot be read ({exc.strerror})") from None
        if not ours:
            shown = ", ".join(bad[:3]) + (f" and {len(bad) - 3} more" if len(bad) > 3 else "")
            raise InputError(f"{option} {text}: holds files the harness did not write ({shown}); "
                             f"name a new or empty folder")
    return path


def _mount_points() -> set[str]:
    """The mount points of this process's mount namespace (``/proc/self/mountinfo``; empty where
    that is unknown): a bind mount of a folder on the same device is one, which ``os.path.ismount``
    does not see."""
    try:
        with open("/proc/self/mountinfo", encoding="utf-8", errors="surrogateescape") as fh:
            fields = [line.split() for line in fh]
    except OSError:
        return set()
    # field 5 is the mount point, with space, tab, newline and backslash written as octal escapes
    return {re.sub(r"\\([0-7]{3})", lambda m: chr(int(m.group(1), 8)), f[4])
            for f in fields if len(f) > 4}


def fixed_folder(path: Path) -> bool:
    """True for an existing folder that cannot be renamed or replaced: a mount point (renaming it
    fails with EBUSY), or one in a parent we may not write (EACCES) or whose sticky bit keeps
    another user's folder in place (EPERM).  Such a folder is written into (:func:`_write_into`)."""
    try:
        if path.is_symlink() or not path.is_dir():
            return False
        if os.path.ismount(path) or str(path) in _mount_points():
            return True
        parent = path.parent
        if not os.access(parent, os.W_OK | os.X_OK):
            return True
        sticky = parent.stat().st_mode & 0o1000
        return bool(sticky) and os.geteuid() not in (0, path.stat().st_uid, parent.stat().st_uid)
    except (OSError, AttributeError):
        return False


# --- writing --------------------------------------------------------------------------------------
def lock_wait_s() -> float:
    """``$HARNESS_LOCK_WAIT`` [s] (default 30): how long a writer waits for another's lock; a value
    that is not a finite number >= 0 is bad input (checked before the work starts)."""
    text = os.environ.get("HARNESS_LOCK_WAIT", "30")
    try:
        wait = float(text)
    except ValueError:
        wait = math.nan
    if not (math.isfinite(wait) and wait >= 0):
        raise InputError(f"HARNESS_LOCK_WAIT={text!r} is not a number of seconds >= 0 (e.g. 30)")
    return wait


class _ParentLock:
    """An exclusive advisory lock (flock) on the parent folder while a set is swapped in (on the
    folder itself, ``folder=target``, while a set is written into a folder that cannot be replaced)."""

    def __init__(self, target: Path, folder: Path | None = None):
        self.target = target
        self.folder = target.parent if folder is None else folder
        self.fd = None

    def __enter__(self):
        import fcntl

        self.folder.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.folder, os.O_RDONLY)
        wait = lock_wait_s()
        t0 = time.monotonic()
        while True:
            try:
                fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return self
            except BlockingIOError:
                if time.monotonic() - t0 > wait:
                    holder = _holder(self.target)
                    os.close(self.fd)
                    self.fd = None
                    raise InputError(f"{self.target} is being written by another harness process"
                                     f"{f' (pid {holder})' if holder else ''}; waited {wait:g} s: "
                                     f"try again when it has finished") from None
                time.sleep(0.05)

    def __exit__(self, *exc):
        if self.fd is not None:
            os.close(self.fd)  # closing releases the flock
        return False


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _siblings(target: Path):
    """``(path, kind, pid)`` of the temporary siblings of ``target`` (pid None when unknown)."""
    name = re.escape(target.name)
    pat = re.compile(_SIBLING.format(name=name) + "$")
    legacy = re.compile(_LEGACY_SIBLING.format(name=name) + "$")
    try:
        entries = os.listdir(target.parent)
    except OSError:
        return
    for e in entries:
        m = pat.match(e)
        if m:
            yield target.parent / e, m.group(1), int(m.group(2))
            continue
        m = legacy.match(e)
        if m:
            yield target.parent / e, "legacy", int(m.group(1)) if m.group(1) else None


def _holder(target: Path) -> int | None:
    for _, kind, pid in [*_siblings(target), *_inner_temporaries(target)]:
        if kind == "tmp" and pid != os.getpid() and _pid_alive(pid):
            return pid
    return None


#: the temporary folder of a set being written into its folder (:func:`_write_into`); hidden and
#: ending in ``.tmp``, so that :func:`_foreign` never counts it as someone else's file
_INNER = re.compile(r"\.harness-tmp-(\d+)-[0-9a-f]+\.tmp$")


def _inner_temporaries(target: Path):
    """``(path, "tmp", pid)`` of the temporary folders inside ``target`` (:data:`_INNER`)."""
    try:
        entries = os.listdir(target)
    except OSError:
        return
    for e in entries:
        m = _INNER.match(e)
        if m:
            yield target / e, "tmp", int(m.group(1))


def _stale(path: Path, pid: int | None) -> bool:
    if pid == os.getpid():
        return False
    try:
        age = time.time() - path.lstat().st_mtime
    except OSError:
        return False
    if pid is None:
        return age > 60.0  # an earlier version's temporary: no pid, judged by age
    return not _pid_alive(pid) or age > _STALE_AGE_S


def remove_stale(target: Path):
    """Remove the temporary siblings that killed writers left beside ``target``; if a crash left no
    set at all but an old one renamed aside, put the newest old one back."""
    olds = []
    for path, kind, pid in _siblings(target):
        if not _stale(path, pid):
            continue
        if kind == "old" and not target.exists():
            olds.append(path)
            continue
        _rmtree(path)
    if olds:
        olds.sort(key=lambda p: p.lstat().st_mtime)
        os.rename(olds[-1], target)
        for p in olds[:-1]:
            _rmtree(p)


def _rmtree(path: Path):
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except OSError:
            pass


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where the system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EXDEV):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap_in(tmp: Path, target: Path):
    if not target.exists():
        os.rename(tmp, target)
        return
    if _exchange(tmp, target):
        fault_point("after-swap")
        _rmtree(tmp)  # now the old set
        return
    old = tmp.with_name(tmp.name.replace(".harness-tmp-", ".harness-old-"))
    os.rename(target, old)
    fault_point("after-swap")
    os.rename(tmp, target)
    _rmtree(old)


def write_set(target, kind: str, write: Callable[[Path], list], files=()) -> Path:
    """Write an output set into ``target`` as a whole; return the folder.

    ``write(folder)`` writes the files into the (temporary) folder and returns their relative names;
    ``kind`` names the command (``run``, ``sweep``, ``report``) in the marker.  The target is checked
    again (:func:`check_target`) under the lock, so a foreign folder that appeared meanwhile is still
    refused.
    """
    from .interrupts import raise_if_interrupted

    raise_if_interrupted()      # a Ctrl-C swallowed on its way (in a ctypes callback) still stops here
    target = check_target(target, files=files, kind=kind)
    if fixed_folder(target):
        with _ParentLock(target, folder=target):
            check_target(target, files=files, kind=kind)
            return _write_into(target, kind, write)
    with _ParentLock(target):
        check_target(target, files=files, kind=kind)
        remove_stale(target)
        tmp = target.parent / f".{target.name}.harness-tmp-{os.getpid()}-{os.urandom(4).hex()}"
        _fill_temporary(tmp, target, kind, write, then=_swap_in)
    return target


def _fill_temporary(tmp: Path, target: Path, kind: str, write: Callable[[Path], list], then=None):
    """Make ``tmp``, write the new set into it (:func:`_write_new_set`) and, if given, ``then(tmp,
    target)``; on any failure ``tmp`` is removed and the old set of ``target`` is left as it was."""
    try:
        os.mkdir(tmp)  # mode 0777 less the umask
        _write_new_set(tmp, kind, write)
        if then is not None:
            then(tmp, target)
    except OSError as exc:
        _rmtree(tmp)
        raise OutputError(f"writing {target}: {exc.strerror or exc}; the previous output is "
                          f"intact") from None
    except BaseException:
        _rmtree(tmp)
        raise


def _write_new_set(tmp: Path, kind: str, write: Callable[[Path], list]):
    """The files (``write(tmp)``) and the marker of a new set, in its temporary folder ``tmp``."""
    fault_point("before-write")
    names = list(write(tmp))
    manifest = {"written_by": "harness", "command": kind, "pid": os.getpid(),
                "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "files": sorted(names)}
    (tmp / MARKER).write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    fault_point("before-swap")


def _write_into(target: Path, kind: str, write: Callable[[Path], list]) -> Path:
    """Write a set into ``target`` itself, a folder that cannot be replaced (:func:`fixed_folder`),
    checked empty or ours (:func:`check_target`): the set is written into a temporary folder
    inside it (:data:`_INNER`); then the old marker is removed first, the old set's entries next,
    and the new entries are renamed in (same file system: each rename is atomic), the marker last."""
    for path, _, pid in list(_inner_temporaries(target)):
        if _stale(path, pid):
            _rmtree(path)
    tmp = target / f".harness-tmp-{os.getpid()}-{os.urandom(4).hex()}.tmp"
    _fill_temporary(tmp, target, kind, write)
    try:
        _move_in(tmp, target)
    except OSError as exc:
        raise OutputError(f"writing {target}: {exc.strerror or exc}; it holds part of the new "
                          f"set (no marker): run again") from None
    finally:
        _rmtree(tmp)
    fault_point("after-swap")
    return target


def _move_in(tmp: Path, target: Path):
    """Replace the entries of ``target`` by those of ``tmp`` (a folder inside it)."""
    (target / MARKER).unlink(missing_ok=True)     # from here on the folder claims no whole set
    for e in os.listdir(target):
        if e != tmp.name:
            _rmtree(target / e)
    for e in sorted(os.listdir(tmp), key=lambda name: name == MARKER):
        os.rename(tmp / e, target / e)


def write_text_files(folder: Path, files: dict) -> list:
    """Write ``{relative name: text}`` into ``folder`` (creating subfolders); return the names."""
    for name, text in files.items():
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(text)
            if name == next(iter(files)):
                fault_point("mid-write")
    return list(files)
