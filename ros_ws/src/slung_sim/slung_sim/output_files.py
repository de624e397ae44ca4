"""Outputs never destroy inputs or earlier results: the one check every tool makes.

Every offline tool that writes files (slung-track, slung-render, slung-compare,
slung-encoder-log) calls :func:`check_outputs` before it does any work, and writes
each file through :func:`replacing`:

- an output that *is* one of the inputs (the same file, by ``os.path.samefile``, or
  the same resolved path) is refused, ``--force`` or not;
- two outputs of one run that are the same file are refused;
- an output that exists already is refused unless ``force`` (as the recorder refuses
  an existing bag folder);
- a file is written to a temporary name beside it and renamed over the final name
  only once complete, so a tool that fails or is killed half-way leaves the earlier
  file (or none), never half of one.

Pure: no ROS, no third-party imports.
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from slung_sim.errors import SlungSimError

#: What the refusal of an existing output tells the user to do.
FORCE_HINT: str = 'give --force to replace it'


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether two paths name the same file or folder: the same inode when both exist
    (hard links, symbolic links, ``./x`` against ``x``), else the same resolved path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()


def check_outputs(outputs: Iterable[str | Path], inputs: Iterable[str | Path] = (),
                  force: bool = False) -> None:
    """Refuse outputs that would destroy an input, each other or an earlier result.

    Parameters
    ----------
    outputs : iterable of path
        Every file the tool is about to write.
    inputs : iterable of path
        Every file or folder the tool reads.
    force : bool
        Replace existing outputs (never inputs).

    Raises
    ------
    SlungSimError
        Naming the output and why it is refused.
    """
    output_paths = [Path(path) for path in outputs]
    input_paths = [Path(path) for path in inputs]
    for index, output in enumerate(output_paths):
        for source in input_paths:
            if same_file(output, source):
                raise SlungSimError(f'output {str(output)!r} is the input {str(source)!r}; '
                                    'give another output name')
        for other in output_paths[:index]:
            if same_file(output, other):
                raise SlungSimError(f'outputs {str(other)!r} and {str(output)!r} are the '
                                    'same file; give another output name')
        if output.is_dir():
            raise SlungSimError(f'output {str(output)!r} is a folder; give a file name')
        if (output.exists() or output.is_symlink()) and not force:
            raise SlungSimError(f'output {str(output)!r} already exists; {FORCE_HINT}')


def temporary_path(path: str | Path) -> Path:
    """The name a file is written under before :func:`replacing` renames it: hidden,
    beside it (so the rename stays on one file system), with the same suffix (a video
    writer picks its container from it)."""
    final = Path(path)
    return final.with_name(f'.{final.stem}.partial-{os.getpid()}{final.suffix}')


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """Write a file under a temporary name, renamed to ``path`` on success.

    Yields the temporary path to write to. On an exception the temporary file is
    removed and ``path`` is left as it was; on success it is renamed over ``path``
    (``os.replace``: atomic on one file system). The parent folder is created.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    partial = temporary_path(final)
    try:
        yield partial
        if not partial.exists():
            raise SlungSimError(f'output {str(final)!r} was not written')
        os.replace(partial, final)
    finally:
        with contextlib.suppress(FileNotFoundError):
            if partial.exists() or partial.is_symlink():
                partial.unlink()


def link_atomically(link: str | Path, target: str | Path) -> None:
    """Make ``link`` a symbolic link to ``target`` in one rename (whatever ``link`` was,
    so the caller checks first with :func:`check_outputs`)."""
    final = Path(link)
    final.parent.mkdir(parents=True, exist_ok=True)
    partial = temporary_path(final)
    with contextlib.suppress(FileNotFoundError):
        partial.unlink()
    partial.symlink_to(target)
    os.replace(partial, final)


__all__ = ['FORCE_HINT', 'check_outputs', 'link_atomically', 'replacing', 'same_file',
           'temporary_path']
