"""Outputs written all or nothing, with the permissions the user's umask asks for.

A file is written under a temporary name in its own folder, then ``os.replace``d, so a reader
never sees a half-written file and a failure leaves the old one (or none) in place. A folder
is built as a temporary sibling and swapped in by two renames (:func:`staged_folder`).

``tempfile.mkstemp``/``mkdtemp`` create 0600/0700 whatever the umask; every temporary output
here is given ``0666 & ~umask`` (files) or ``0777 & ~umask`` (folders) before it takes its
final name, as ``open``/``mkdir`` would. OS failures become :class:`OutputError` naming the
final path and the OS reason.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from hybrid_vio.errors import OutputError


def current_umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux /proc)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: the classic set-and-restore
    os.umask(mask)
    return mask


def file_mode() -> int:
    return 0o666 & ~current_umask()


def dir_mode() -> int:
    return 0o777 & ~current_umask()


def cannot_write(path: str | os.PathLike, exc: OSError) -> OutputError:
    """The typed error for an OS failure while writing ``path`` (its final name, not the temp)."""
    return OutputError(f"{path}: cannot write ({exc.strerror or exc})")


def clobbers(out: str | os.PathLike, source: str | os.PathLike) -> bool:
    """True when writing (or replacing) ``out`` would destroy ``source``: the same file or
    folder, or ``source`` lies inside the folder ``out`` (symlinks resolved)."""
    ro, rs = Path(out).resolve(), Path(source).resolve()
    return ro == rs or ro in rs.parents


def make_parent(path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)  # mkdir honours the umask itself
    except OSError as exc:
        # a regular file on the way gives ENOTDIR or, one level up, a misleading EEXIST: name it
        blocker = next((p for p in path.parents if p.is_file()), None)
        if blocker is not None:
            raise OutputError(f"{path}: cannot write ({os.strerror(errno.ENOTDIR)}: {blocker} is a file, not a folder)") from None
        raise cannot_write(path, exc) from None


def check_writable(path: str | os.PathLike, folder: bool = False) -> None:
    """Fails now, not after the work, when ``path`` could not be written: its parent cannot be
    made or written (read-only, a path under a regular file) or, for a file, it is a folder."""
    path = Path(path)
    if not folder and path.is_dir():
        raise OutputError(f"{path}: is a folder, expected a file name")
    make_parent(path)
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=path.parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise cannot_write(path, exc) from None


def publish_mode(folder: str | os.PathLike) -> None:
    """Gives a finished output folder that a writer made with mkdtemp (0700) the umask's mode;
    what lies inside was made by open/mkdir, which honour the umask already."""
    folder = Path(folder)
    if folder.is_dir() and not folder.is_symlink():
        os.chmod(folder, dir_mode())


@contextmanager
def atomic_path(path: str | os.PathLike, suffix: str = ".tmp"):
    """Yields a temporary path beside ``path`` for a writer that wants a file name (savefig,
    torch.onnx.export); on success it gets the umask's mode and replaces ``path``."""
    path = Path(path)
    make_parent(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise cannot_write(path, exc) from None
    try:
        yield Path(tmp)
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except OSError as exc:
        _unlink_quietly(tmp)
        raise cannot_write(path, exc) from None
    except BaseException:
        _unlink_quietly(tmp)
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def _unlink_quietly(path: str | os.PathLike) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass  # already gone, or the folder itself is unwritable: nothing was published


def make_temp_dir(parent: Path, prefix: str) -> Path:
    """A fresh folder in ``parent`` with the umask's mode (mkdtemp's 0700 otherwise)."""
    tmp = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    os.chmod(tmp, dir_mode())
    return tmp


def check_replaceable(dst: Path, overwrite: bool, owned_marker: str | None = None) -> None:
    """Refuses an existing output unless ``overwrite``; a folder holding ``owned_marker`` (an
    earlier output of the same command) may always be replaced."""
    if not dst.exists() and not dst.is_symlink():
        return
    if dst.is_dir() and clobbers(dst, Path.cwd()):
        raise OutputError(f"{dst}: is the current folder or holds it; an output folder is replaced whole, so choose a folder of its own")
    if overwrite:
        return
    if dst.is_dir():
        entries = list(dst.iterdir())
        if not entries or (owned_marker is not None and (dst / owned_marker).is_file()):
            return
        count = f"{len(entries)} entr{'y' if len(entries) == 1 else 'ies'}"
        raise OutputError(f"{dst}: output folder is not empty ({count}, e.g. {entries[0].name}); pass --overwrite to replace it")
    raise OutputError(f"{dst}: output exists and is not a folder; pass --overwrite to replace it")


def replace_dir(tmp: Path, dst: Path) -> None:
    """Puts the finished folder ``tmp`` at ``dst``: the old ``dst`` is renamed aside first and
    put back if the second rename fails, so ``dst`` is always either old or new, whole."""
    old = None
    if dst.exists() or dst.is_symlink():
        old = dst.with_name(f".{dst.name}.old-{os.getpid()}")
        os.rename(dst, old)
    try:
        os.rename(tmp, dst)
    except OSError:
        if old is not None:
            os.rename(old, dst)
        raise
    if old is not None:
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old, ignore_errors=True)
        else:
            old.unlink()


@contextmanager
def staged_folder(dst: str | os.PathLike, *, overwrite: bool = False, owned_marker: str | None = None):
    """Yields a temporary sibling folder to fill; on success it replaces ``dst`` whole, on any
    error (or Ctrl-C) it is removed and ``dst`` is left as it was."""
    dst = Path(dst)
    check_replaceable(dst, overwrite, owned_marker)
    make_parent(dst)
    try:
        tmp = make_temp_dir(dst.parent, f".{dst.name}.tmp-")
    except OSError as exc:
        raise cannot_write(dst, exc) from None
    try:
        yield tmp
        replace_dir(tmp, dst)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise cannot_write(dst, exc) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


@contextmanager
def replaced_in_place(dst: str | os.PathLike, *, overwrite: bool = False, owned_marker: str | None = None):
    """For outputs that must be built at their final path (files inside record it): the old
    ``dst`` is renamed aside, a fresh ``dst`` is yielded; success removes the old one, any
    error removes the partial new one and puts the old one back."""
    dst = Path(dst)
    check_replaceable(dst, overwrite, owned_marker)
    make_parent(dst)
    old = dst.with_name(f".{dst.name}.old-{os.getpid()}") if dst.exists() or dst.is_symlink() else None
    try:
        if old is not None:
            os.rename(dst, old)
        dst.mkdir()
    except OSError as exc:
        if old is not None and old.exists() and not dst.exists():
            os.rename(old, dst)
        raise cannot_write(dst, exc) from None
    try:
        yield dst
    except BaseException:
        shutil.rmtree(dst, ignore_errors=True)
        if old is not None:
            os.rename(old, dst)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True) if old.is_dir() and not old.is_symlink() else old.unlink()
