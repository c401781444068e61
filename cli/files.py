"""The command's checks of the paths it is given, and how it opens and writes files.

Each check raises CommandError (EXIT_USAGE) with one line that names the path and what to
do about it."""

from __future__ import annotations

import os
import secrets

from .errors import EXIT_USAGE, CommandError


def same_file(path: str, other: str) -> bool:
    """Whether two paths name one file: the same real path, or one file under two names
    (a hard link)."""
    if os.path.realpath(path) == os.path.realpath(other):
        return True
    try:
        return os.path.samefile(path, other)
    except OSError:  # either is missing: then only the real paths could be the same
        return False


def not_the_input(path: str, source: str, option: str, advice: str) -> None:
    if source and same_file(path, source):
        raise CommandError(f"{option} {path} is the input file: {advice}", EXIT_USAGE)


def not_a_library(path: str, option: str) -> None:
    """Refuse (EXIT_USAGE) a path that is a library the open file links: writing it would
    replace what the level is made of (its next bake would find no sun)."""
    import bpy

    for library in bpy.data.libraries:
        linked = os.path.abspath(bpy.path.abspath(library.filepath, library=library.library))
        if same_file(path, linked):
            raise CommandError(f"{option} {path} is the library '{library.name}' that the "
                                "input links: name another file", EXIT_USAGE)


def writable_file(path: str, option: str) -> None:
    """Refuse (EXIT_USAGE) a path whose folder cannot be written to, that is a folder, a
    symbolic link or no regular file (a device, a pipe): the result is written beside it and
    renamed into place, which would replace the link or the device by a regular file."""
    utf8_path(path, option)
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
        raise CommandError(f"cannot write to {folder}", EXIT_USAGE)
    if os.path.isdir(path):
        raise CommandError(f"cannot write to {path}: it is a folder", EXIT_USAGE)
    named = f"{option} {path}"
    if os.path.islink(path):
        raise CommandError(f"{named} is a symbolic link: give the file it points to",
                            EXIT_USAGE)
    if os.path.lexists(path) and not os.path.isfile(path):
        raise CommandError(f"{named} is not a regular file (a device or a pipe?)"
                            + ("; '--json -' prints the report on stdout"
                               if option == "--json" else ""), EXIT_USAGE)


def utf8_path(path: str, what: str) -> None:
    """Refuse (EXIT_USAGE) a path Blender cannot take: one whose bytes are not UTF-8 (the
    shell passes them through as they are; Blender decodes paths as UTF-8)."""
    try:
        path.encode("utf-8")
    except UnicodeEncodeError as error:
        shown = os.fsencode(path).decode("utf-8", "backslashreplace")
        raise CommandError(f"{what} {shown} holds bytes that are not UTF-8, which Blender "
                            "cannot read: rename it", EXIT_USAGE) from error


def temporary_beside(target: str) -> str:
    """A new, empty, hidden file in target's folder, made with the mode a new file gets
    (the umask's); its path."""
    folder, name = os.path.split(os.path.abspath(target))
    while True:
        path = os.path.join(folder, f".{name[:64]}.{secrets.token_hex(4)}.tmp")
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            return path
        except FileExistsError:
            continue


def first_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return text[-1] if text else type(error).__name__


def open_blend(path: str) -> None:
    import bpy
    utf8_path(path, "the input")
    if os.path.isdir(path):
        raise CommandError(f"{path} is a folder, not a .blend file", EXIT_USAGE)
    if not os.path.isfile(path):
        raise CommandError(f"no such file: {path}", EXIT_USAGE)
    try:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(path), load_ui=False)
    except RuntimeError as error:
        raise CommandError(f"cannot open {path}: {first_line(error)}", EXIT_USAGE) from error
