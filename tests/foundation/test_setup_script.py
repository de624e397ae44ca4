"""setup.sh reports missing system tools with what to install, before touching anything."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
#: What setup.sh needs from the system besides the tools under test.
BASICS = ['bash', 'dirname', 'cat', 'cut', 'sha256sum', 'grep', 'sed', 'env']


def _path_without(tmp_path: Path, missing: set[str]) -> str:
    bin_dir = tmp_path / 'bin'
    bin_dir.mkdir()
    python = Path(os.environ.get('SLUNG_PYTHON_FOR_TEST', shutil.which('python3.11') or ''))
    tools = {name: shutil.which(name)
             for name in [*BASICS, 'cmake', 'gcc', 'cc', 'g++', 'c++', 'make']}
    tools['python3.11'] = str(python.resolve()) if python.name else None
    for name, target in tools.items():
        if target and name not in missing:
            (bin_dir / name).symlink_to(target)
    return str(bin_dir)


@pytest.mark.parametrize('missing, advice', [
    ({'cmake'}, 'cmake >= 3.22 (apt-get install cmake)'),
    ({'gcc', 'cc'}, 'a C compiler (apt-get install build-essential)'),
    ({'python3.11'}, 'python3.11 (apt-get install python3.11 python3.11-venv python3.11-dev)'),
])
def test_missing_tool_is_named_with_its_package(tmp_path: Path, missing: set[str],
                                                advice: str) -> None:
    if shutil.which('python3.11') is None and 'python3.11' not in missing:
        pytest.skip('no python3.11 on PATH to keep')
    result = subprocess.run(
        [str(REPO_ROOT / 'setup.sh'), '--no-run'],
        env={'PATH': _path_without(tmp_path, missing), 'HOME': str(tmp_path)},
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert 'missing system tools' in result.stderr
    assert advice in result.stderr


def test_unknown_option_is_refused() -> None:
    result = subprocess.run([str(REPO_ROOT / 'setup.sh'), '--frobnicate'],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "unknown option '--frobnicate'" in result.stderr
