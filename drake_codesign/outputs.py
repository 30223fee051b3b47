"""Output files and folders that are never half-written.

:func:`write_atomically` writes one file through a temporary file in the same
folder and ``os.replace``; the file gets the permissions an ordinary ``open``
would give it (0666 minus the umask), not ``mkstemp``'s private 0600.

:func:`staged_output`: everything a command writes goes into a staging folder
next to the target; only when every file is complete are they moved into the
target one by one (``os.replace``, atomic per file). Files already in the target
that the command does not produce are left alone; on failure the staging folder
is removed and the target is untouched.

With ``owned=...`` (what ``run`` and ``plan`` use) the command owns the folder:
the completed staging folder replaces the target as a whole (the old folder is
renamed aside, the staging folder renamed into place, the old one removed), so no
output of an earlier run survives beside the new ones (e.g. a replay.html after
``--no-html``). A target holding a file the command would not write is refused
(InputError) before any work and left untouched: a command never deletes what it
did not write.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from drake_codesign.errors import InputError


def _umask() -> int:
    """The process umask (read by setting it and putting it back at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomically(path: str | os.PathLike[str], write: Callable[[Path], None]) -> Path:
    """Creates ``path`` complete or not at all: ``write(temporary)`` then ``os.replace``.

    Args:
        path: the file to create or replace (its folder is created if missing).
        write: writes the whole content to the temporary file it is given.

    Returns:
        ``path`` as a Path. The file has mode 0666 minus the umask.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(descriptor)
    temporary = Path(name)
    try:
        write(temporary)
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def write_text_atomically(path: str | os.PathLike[str], text: str) -> Path:
    """:func:`write_atomically` for UTF-8 text."""
    return write_atomically(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))


def check_output_file(path: str | os.PathLike[str], option: str) -> None:
    """Raises InputError (naming ``option``) when ``path`` cannot be a file to write: an
    existing folder, or below something that is not a folder. Checked before long work
    (a synthesis), so that its result is not lost to a traceback at the end."""
    path = Path(path)
    if path.is_dir():
        raise InputError(option, "", f"{str(path)!r} is a folder, expected a file path")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(option, "", f"{str(parent)!r} is not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(option, "", f"cannot write into {str(parent)!r}")
            return


def check_not_a_file(target: str | os.PathLike[str]) -> None:
    """Raises InputError when the output folder ``target`` exists and is not a folder, or
    lies below a file (``--out notes.txt/run``)."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise InputError(str(target), "", "output path exists and is not a folder")
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(str(target), "", f"{str(parent)!r} is a file, not a folder")
            return


def check_owned(target: Path, owned: Callable[[str], bool]) -> None:
    """Raises InputError when the folder ``target`` holds an entry ``owned`` does not accept,
    or ``target`` exists and is not a folder (so ``plan`` refuses it before planning). A
    missing target passes.
    """
    target = Path(target)
    check_not_a_file(target)
    if not target.is_dir():
        return
    foreign = sorted(entry.name for entry in target.iterdir() if not owned(entry.name))
    if foreign:
        raise InputError(
            str(target),
            "",
            f"output folder holds {foreign[0]!r}, which this command does not write; it "
            "replaces the folder as a whole, so choose another --out or move the file",
        )


def _replace_folder(staging: Path, target: Path) -> None:
    """Puts the folder ``staging`` in the place of ``target`` (removing the old one)."""
    os.chmod(staging, 0o777 & ~_umask())
    if not target.exists():
        os.replace(staging, target)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    os.rmdir(old)
    os.replace(target, old)
    try:
        os.replace(staging, target)
    except BaseException:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


@contextmanager
def staged_output(target: Path, owned: Callable[[str], bool] | None = None) -> Iterator[Path]:
    """Yields a staging folder whose files land in ``target`` when the block succeeds.

    Args:
        target: the output folder.
        owned: None: the files are moved into ``target`` one by one, others left alone.
            Otherwise ``owned(name)`` says which entry names the command writes; the
            target is then replaced as a whole (see the module docstring), and refused
            up front when it holds an entry ``owned`` rejects.

    Raises:
        InputError: ``target`` cannot be created or written, or holds foreign files.
    """
    target = Path(target)
    try:
        check_not_a_file(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        if owned is not None:
            check_owned(target, owned)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    except OSError as error:
        raise InputError(
            str(target), "", f"cannot write the output folder: {error.strerror}"
        ) from None
    try:
        yield staging
        try:
            if owned is not None:
                check_owned(target, owned)
                _replace_folder(staging, target)
                return
            target.mkdir(exist_ok=True)
            for item in sorted(staging.iterdir()):
                os.replace(item, target / item.name)
        except OSError as error:
            raise InputError(str(target), "", f"cannot write: {error.strerror}") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
