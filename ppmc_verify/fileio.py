"""User files in and out: bounded reads of regular files, atomic outputs that never replace by accident.

Inputs (:func:`read_text_file`, :func:`parse_toml`, :func:`parse_json`): regular
files only (a FIFO, a device such as ``/dev/zero`` or a socket is refused before
a byte is read -- it could block or never end), at most :data:`SIZE_LIMITS`
bytes per kind of file, UTF-8, and at most :data:`MAX_NESTING` levels of
tables/arrays.  Every failure is one :class:`~ppmc_verify.errors.InputError`
(or the caller's subclass) naming the file and the rule.

Outputs (:func:`check_writable`, :func:`atomic_write`, :func:`atomic_write_set`):

* checked before any work: the target is not a directory, its directory is (or
  can be created as) a writable directory, it does not exist unless ``force``,
  and no other running ppmc-verify has claimed it (a lock file
  ``.NAME.lock`` held with ``fcntl.lockf`` for as long as the process may write
  it: two ``certify -o same.json`` -- the second is refused before its work);
* written to a temporary file ``.NAME.<pid>.<random>.tmp`` beside the target,
  fsync-ed, then put in place **without ever replacing a file that appeared
  meanwhile** (``os.link`` of the temporary file, which fails if the target
  exists; ``renameat2(RENAME_NOREPLACE)`` where hard links are not supported);
  with ``force`` by ``os.replace``;
* temporary files of a process that no longer runs (killed mid-write) are
  removed by the next write into the same directory;
* a *set* of files (the report's HTML, PDF and certificate) is placed all or
  none: every payload is complete on disk before the first target is touched,
  a manifest ``.NAME.<pid>.set`` lists the set while it is placed, and a set
  left half-placed by a killed process is rolled back (new files removed, the
  previous versions restored) by the next write into that directory.

Limits are documented in docs/limits.md.
"""

from __future__ import annotations

import atexit
import errno
import json
import os
import re
import secrets
import stat
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ppmc_verify.errors import InputError, OutputExistsError

KiB, MiB = 1024, 1024 * 1024

#: Largest input file per kind (the ``what`` of :func:`read_text_file`) [bytes].
SIZE_LIMITS: dict[str, int] = {
    "gain set": 1 * MiB,
    "scenario": 1 * MiB,
    "sweep spec": 1 * MiB,
    "PWA": 16 * MiB,
    "certificate": 64 * MiB,
}
#: Limit for a kind not listed in :data:`SIZE_LIMITS` [bytes].
DEFAULT_SIZE_LIMIT = 16 * MiB
#: Deepest nesting of tables/arrays (TOML) or objects/arrays (JSON).
MAX_NESTING = 32
#: A temporary file of the old naming (no pid) older than this is stale [s].
_LEGACY_TMP_AGE = 600.0


# --------------------------------------------------------------------------- inputs


def _limit(what: str) -> int:
    return SIZE_LIMITS.get(what, DEFAULT_SIZE_LIMIT)


def read_bytes_file(path: str | Path, *, what: str, error: type[InputError] = InputError,
                    max_bytes: int | None = None) -> bytes:
    """The bytes of a user file: a regular file of at most ``max_bytes`` (default: :data:`SIZE_LIMITS`).

    The file is opened non-blocking and checked with ``fstat`` before reading, so a FIFO
    never blocks and ``/dev/zero`` is never read.
    """
    p = Path(path)
    cap = _limit(what) if max_bytes is None else max_bytes
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{what} file '{p}' does not exist") from None
    except IsADirectoryError:
        raise error(f"{what} file '{p}' is a directory, not a file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the name
        raise error(f"{what} file '{p}' cannot be opened ({getattr(exc, 'strerror', None) or exc})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{what} file '{p}' is a directory, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{what} file '{p}' is not a regular file (a FIFO, device or socket); give a file")
        if st.st_size > cap:
            raise error(f"{what} file '{p}' has {st.st_size} bytes; the limit is {cap} bytes (docs/limits.md)")
        chunks, n = [], 0
        while True:  # a file growing while read (or a /proc file with st_size 0): still capped
            try:
                chunk = os.read(fd, min(1 * MiB, cap + 1 - n))
            except BlockingIOError:  # pragma: no cover - regular files do not block
                continue
            if not chunk:
                break
            chunks.append(chunk)
            n += len(chunk)
            if n > cap:
                raise error(f"{what} file '{p}' has more than {cap} bytes, the limit (docs/limits.md)")
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"{what} file '{p}' cannot be read ({exc.strerror})") from None
    finally:
        os.close(fd)


def require_regular_file(path: str | Path, *, what: str, error: type[InputError] = InputError) -> Path:
    """Refuse a path that is not an existing regular file, without opening it (a FIFO would block).

    For readers outside this module (the checker reads its own files): a check by ``stat``,
    so a file swapped for a FIFO between this check and the open is not caught.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise error(f"{what} file '{p}' does not exist") from None
    except (OSError, ValueError) as exc:
        raise error(f"{what} file '{p}' cannot be read ({getattr(exc, 'strerror', None) or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{what} file '{p}' is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{what} file '{p}' is not a regular file (a FIFO, device or socket); give a file")
    return p


def read_text_file(path: str | Path, *, what: str, error: type[InputError] = InputError,
                   max_bytes: int | None = None) -> str:
    """The UTF-8 text of a user file; every failure is one ``error`` naming the file.

    ``what`` names the kind of file in the message ("gain set", "scenario", ...) and
    selects its size limit (:data:`SIZE_LIMITS`).
    """
    raw = read_bytes_file(path, what=what, error=error, max_bytes=max_bytes)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{Path(path)}: not a UTF-8 text file (byte {exc.start})") from None


def nesting_depth(obj: Any, limit: int = MAX_NESTING) -> int:
    """Depth of nested dicts/lists (iterative: never recurses); stops counting above ``limit``."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(obj, 0)]
    while stack:
        node, d = stack.pop()
        if isinstance(node, dict):
            children = node.values()
        elif isinstance(node, list):
            children = node
        else:
            continue
        d += 1
        deepest = max(deepest, d)
        if deepest > limit:
            return deepest
        stack.extend((c, d) for c in children if isinstance(c, (dict, list)))
    return deepest


def _check_nesting(data: Any, source: str, error: type[InputError]) -> None:
    if nesting_depth(data) > MAX_NESTING:
        raise error(f"{source}: nested more than {MAX_NESTING} levels deep (tables/arrays); the limit (docs/limits.md)")


def parse_toml(text: str, *, source: str, error: type[InputError] = InputError) -> dict:
    """Parse TOML text; a syntax error is one ``error`` naming ``source`` and the position.

    Nesting deeper than :data:`MAX_NESTING` is refused (the parser itself recurses).
    """
    import tomllib

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML ({exc})") from None
    except RecursionError:
        raise error(f"{source}: nested more than {MAX_NESTING} levels deep (tables/arrays); the limit (docs/limits.md)") from None
    _check_nesting(data, source, error)
    return data


def parse_json(text: str, *, source: str, error: type[InputError] = InputError) -> Any:
    """Parse JSON text strictly: no NaN/Infinity, at most :data:`MAX_NESTING` levels, one ``error`` on failure."""

    def no_constant(name: str) -> Any:
        raise error(f"{source}: {name} is not a JSON number (non-finite values are not allowed)")

    try:
        data = json.loads(text, parse_constant=no_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{source}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise error(f"{source}: nested more than {MAX_NESTING} levels deep (objects/arrays); the limit (docs/limits.md)") from None
    except ValueError as exc:  # e.g. an integer literal longer than Python's digit limit
        if isinstance(exc, InputError):
            raise
        raise error(f"{source}: not valid JSON ({str(exc).splitlines()[0][:120]})") from None
    _check_nesting(data, source, error)
    return data


# --------------------------------------------------------------------------- output claims


_CLAIMS: dict[str, tuple[int, Path]] = {}


def _claim(path: Path) -> None:
    """Hold ``.NAME.lock`` beside ``path`` until written or the process ends (refuse if another holds it)."""
    key = os.path.abspath(path)
    if key in _CLAIMS:
        return
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no claims
        return
    lock = path.parent / f".{path.name}.lock"
    for _ in range(10):
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputError(
                f"output '{path}' is being written by another running ppmc-verify (lock {lock}); "
                "wait for it to finish or choose another output"
            ) from None
        try:  # the previous holder may have unlinked the lock between our open and our lock
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            _CLAIMS[key] = (fd, lock)
            return
        os.close(fd)
    raise InputError(f"output '{path}': cannot take its lock {lock} (it keeps changing)")  # pragma: no cover


def release(path: str | Path) -> None:
    """Give up the claim on ``path`` (after it is written, or when the process no longer will)."""
    entry = _CLAIMS.pop(os.path.abspath(Path(path)), None)
    if entry is not None:
        fd, lock = entry
        try:
            os.unlink(lock)
        except OSError:
            pass
        os.close(fd)


def _release_all() -> None:
    if os.getpid() != _OWNER_PID:  # a forked child never releases its parent's claims
        return
    for key in list(_CLAIMS):
        release(key)


_OWNER_PID = os.getpid()
atexit.register(_release_all)


def _after_fork_in_child() -> None:
    # fcntl locks are not inherited: the child holds nothing, and must not unlink the parent's locks
    _CLAIMS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


# --------------------------------------------------------------------------- outputs


def check_output_directory(path: str | Path) -> None:
    """Refuse (InputError) unless the directory of ``path`` is, or can be created as, a writable directory."""
    _writable_dir(Path(path))


def _writable_dir(path: Path) -> None:
    """The directory of ``path`` is a writable directory, or can be created in a writable one."""
    parent = path.parent
    probe = parent
    while not probe.exists():
        if probe.is_symlink():
            raise InputError(f"output '{path}': '{probe}' is a dangling symbolic link")
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"output '{path}': '{probe}' is a file, not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"output '{path}': directory '{probe}' is not writable")


def check_writable(paths: Iterable[str | Path], *, force: bool, claim: bool = True) -> None:
    """Refuse before any work is done if an output cannot or must not be written.

    Each path: not a directory; its directory writable (missing directories are
    created, inside a writable one); absent unless ``force``; not claimed by another
    running ppmc-verify.  With ``claim`` (default) the path is claimed for this process
    (released when written, or at exit).

    Raises
    ------
    OutputExistsError
        If an output exists and ``force`` is false.
    InputError
        For every other reason (named).
    """
    for p in paths:
        path = Path(p)
        if "\x00" in str(path):
            raise InputError(f"output {str(path)!r}: a file name cannot contain a NUL byte")
        if path.is_dir():
            raise InputError(f"output '{path}' is a directory; give a file name")
        _writable_dir(path)
        if path.exists() and not force:
            raise OutputExistsError(f"output '{path}' exists; pass --force to replace it")
        if claim:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InputError(f"output '{path}': cannot create its directory ({exc.strerror})") from None
            _claim(path)


_TMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[0-9a-f]{8}\.(?P<kind>tmp|bak)$")
_SET_RE = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.set$")
_LEGACY_RE = re.compile(r"^\.(?P<name>.+)\.[A-Za-z0-9_]{8}\.tmp$")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def cleanup_stale(directory: str | Path) -> list[Path]:
    """Remove this tool's leftovers in ``directory`` from processes that no longer run.

    First roll back half-placed sets (their manifests), then delete temporary and
    backup files.  Returns what was removed or restored.
    """
    d = Path(directory)
    done: list[Path] = []
    try:
        names = os.listdir(d)
    except OSError:
        return done
    for n in names:
        m = _SET_RE.match(n)
        if m and not _alive(int(m.group("pid"))):
            done.extend(_roll_back(d / n))
    for n in (x for x in os.listdir(d) if x.startswith(".")):
        if n.endswith(".lock") and len(n) > 6:
            if _remove_stale_lock(d / n, d / n[1:-5]):
                done.append(d / n)
            continue
        m = _TMP_RE.match(n)
        stale = bool(m) and not _alive(int(m.group("pid")))  # type: ignore[union-attr]
        if not m and _LEGACY_RE.match(n):
            try:
                stale = time.time() - os.stat(d / n).st_mtime > _LEGACY_TMP_AGE
            except OSError:
                stale = False
        if stale:
            try:
                os.unlink(d / n)
                done.append(d / n)
            except OSError:
                pass
    return done


def _remove_stale_lock(lock: Path, target: Path) -> bool:
    """Delete a claim's lock file that no process holds (its holder was killed)."""
    if os.path.abspath(target) in _CLAIMS:  # ours: opening it again would drop our own lock
        return False
    try:
        import fcntl

        fd = os.open(lock, os.O_RDWR | getattr(os, "O_CLOEXEC", 0))
    except (ImportError, OSError):
        return False
    try:
        fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return False  # held: a live writer
    try:
        os.unlink(lock)
    except OSError:
        pass
    os.close(fd)
    return True


def _roll_back(manifest: Path) -> list[Path]:
    """Undo a set a killed process was placing: new targets removed, previous versions restored."""
    touched: list[Path] = []
    try:
        entries = json.loads(manifest.read_text(encoding="utf-8"))["entries"]
    except (OSError, ValueError, KeyError, TypeError):
        entries = []
    for e in entries:
        tmp, target, backup = Path(e["tmp"]), Path(e["target"]), e.get("backup")
        try:
            placed = target.exists() and (not tmp.exists() or os.stat(tmp).st_ino == os.stat(target).st_ino)
            if placed:
                if backup and Path(backup).exists():
                    os.replace(backup, target)
                else:
                    os.unlink(target)
                touched.append(target)
        except OSError:
            pass
        for f in (tmp, Path(backup) if backup else None):
            if f is not None:
                try:
                    os.unlink(f)
                except OSError:
                    pass
    try:
        os.unlink(manifest)
    except OSError:
        pass
    return touched


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - some filesystems refuse
        pass
    finally:
        os.close(fd)


def _side_name(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.{kind}")


def _write_temp(path: Path, payload: bytes) -> Path:
    tmp = _side_name(path, "tmp")
    # 0o666 & ~umask: an output gets the permissions a plain open() would give
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return tmp


def _renameat2_noreplace(src: Path, dst: Path) -> bool:
    """``renameat2(..., RENAME_NOREPLACE)`` through libc; False where unavailable."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    AT_FDCWD, RENAME_NOREPLACE = -100, 1
    if fn(AT_FDCWD, os.fsencode(src), AT_FDCWD, os.fsencode(dst), RENAME_NOREPLACE) == 0:
        return True
    err = ctypes.get_errno()
    if err == errno.EEXIST:
        raise FileExistsError(errno.EEXIST, os.strerror(err), str(dst))
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(dst))


def _place(tmp: Path, path: Path, *, force: bool) -> None:
    """Move the complete ``tmp`` to ``path``; without ``force`` never over a file that exists now."""
    if force:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise OutputExistsError(f"output '{path}' appeared while it was being written; pass --force to replace it") from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV, errno.EMLINK, errno.ENOSYS):
            raise
        try:
            if _renameat2_noreplace(tmp, path):
                return
        except FileExistsError:
            raise OutputExistsError(f"output '{path}' appeared while it was being written; pass --force to replace it") from None
        if path.exists():  # pragma: no cover - last resort: no hard links, no renameat2
            raise OutputExistsError(f"output '{path}' exists; pass --force to replace it") from None
        os.rename(tmp, path)  # pragma: no cover
        return
    os.unlink(tmp)


def _payload(data: bytes | str) -> bytes:
    return data.encode("utf-8") if isinstance(data, str) else data


def _prepare(path: Path, force: bool) -> None:
    check_writable([path], force=force)
    path.parent.mkdir(parents=True, exist_ok=True)
    cleanup_stale(path.parent)


def atomic_write(path: str | Path, data: bytes | str, *, force: bool = False) -> Path:
    """Write ``data`` to ``path`` through a temporary file; never replace without ``force``.

    Raises
    ------
    OutputExistsError
        If ``path`` exists (or appears while writing) and ``force`` is false.
    """
    path = Path(path)
    try:
        _prepare(path, force)
        tmp = _write_temp(path, _payload(data))
        try:
            _place(tmp, path, force=force)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        _fsync_dir(path.parent)
    finally:
        release(path)
    return path


def atomic_write_set(items: Sequence[tuple[str | Path, bytes | str]], *, force: bool = False) -> list[Path]:
    """Write several files as one set: all of them or none (see the module docstring).

    Every payload is written and fsync-ed to a temporary file first; then a manifest is
    written and the targets are placed one after the other; a failure while placing rolls
    the placed ones back (a previous version, replaced under ``force``, is restored).

    Raises
    ------
    OutputExistsError
        If a target exists (or appears) and ``force`` is false; nothing is then written.
    """
    paths = [Path(p) for p, _ in items]
    if len({os.path.abspath(p) for p in paths}) != len(paths):
        raise InputError("the outputs of one set must be different files: " + ", ".join(map(str, paths)))
    try:
        return _write_set(paths, items, force)
    finally:
        for p in paths:
            release(p)


def _write_set(paths: list[Path], items: Sequence[tuple[str | Path, bytes | str]], force: bool) -> list[Path]:
    for p in paths:
        _prepare(p, force)
    entries: list[dict[str, Any]] = []
    manifest = paths[0].with_name(f".{paths[0].name}.{os.getpid()}.set") if paths else None
    try:
        for p, (_, data) in zip(paths, items):
            entries.append({"tmp": str(_write_temp(p, _payload(data))), "target": str(p), "backup": None})
        if manifest is None:
            return []
        for e in entries:  # backups of what force will replace, so that a roll-back can restore it
            target = Path(e["target"])
            if force and target.exists():
                b = _side_name(target, "bak")
                os.link(target, b)
                e["backup"] = str(b)
        manifest.write_text(json.dumps({"entries": entries}), encoding="utf-8")
        _fsync_dir(manifest.parent)
        try:
            for e in entries:
                _place(Path(e["tmp"]), Path(e["target"]), force=force)
        except BaseException:
            _roll_back(manifest)
            raise
        for e in entries:
            if e["backup"]:
                os.unlink(e["backup"])
        for d in {p.parent for p in paths}:
            _fsync_dir(d)
        os.unlink(manifest)
    except BaseException:
        for e in entries:
            for f in (e["tmp"], e["backup"]):
                if f:
                    try:
                        os.unlink(f)
                    except OSError:
                        pass
        if manifest is not None:
            try:
                os.unlink(manifest)
            except OSError:
                pass
        raise
    return paths


__all__ = [
    "SIZE_LIMITS",
    "DEFAULT_SIZE_LIMIT",
    "MAX_NESTING",
    "read_bytes_file",
    "require_regular_file",
    "read_text_file",
    "parse_toml",
    "parse_json",
    "nesting_depth",
    "check_writable",
    "check_output_directory",
    "release",
    "cleanup_stale",
    "atomic_write",
    "atomic_write_set",
]
