"""Style: ruff (pycodestyle, pyflakes, pydocstyle layout; config in the repository's ruff.toml).

Zero findings in the package, its tests and bench/, one test per file so a finding names its
file; and no comment anywhere that silences E402 (module import not at top): imports go at
the top, or into the function that needs them.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1]          # the ament_python package folder
ROOT = PKG.parent                                   # the repository (ruff.toml, bench/)
CONFIG = ROOT / 'ruff.toml'
TREES = [PKG / 'passive_swimmer_ros', PKG / 'test', PKG / 'launch', PKG / 'setup.py', ROOT / 'bench']
FILES = sorted(p for t in TREES if t.exists() for p in ([t] if t.is_file() else t.rglob('*.py')))
NOQA_E402 = re.compile(r'#\s*noqa\s*:[^\n]*\bE402\b', re.IGNORECASE)


@pytest.fixture(scope='module')
def findings() -> dict[str, list[str]]:
    if not CONFIG.exists():
        pytest.fail(f'{CONFIG} is missing (the style check runs from a source checkout)')
    cmd = [sys.executable, '-m', 'ruff', 'check', '--config', str(CONFIG), '--output-format', 'json',
           '--no-cache', *map(str, FILES)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode in (0, 1), f'ruff did not run (./run setup installs it): {p.stderr.strip()}'
    out: dict[str, list[str]] = {}
    for f in json.loads(p.stdout or '[]'):
        out.setdefault(str(Path(f['filename']).resolve()), []).append(
            f"{f['location']['row']}:{f['location']['column']} {f['code']} {f['message']}")
    return out


def test_there_are_files_to_check():
    assert len(FILES) > 20 and CONFIG.exists()
    assert 'line-length = 120' in CONFIG.read_text()


@pytest.mark.parametrize('path', FILES, ids=[str(p.relative_to(ROOT)) for p in FILES])
def test_ruff_finds_nothing(findings, path):
    assert findings.get(str(path), []) == []


@pytest.mark.parametrize('path', FILES, ids=[str(p.relative_to(ROOT)) for p in FILES])
def test_no_noqa_e402(path):
    lines = [f'{i}: {line.strip()}' for i, line in enumerate(path.read_text().splitlines(), 1)
             if NOQA_E402.search(line)]
    assert lines == []


def test_the_checker_finds_what_it_should(tmp_path):
    """ruff with this config reports an unused import, a long line and a NOQA-free late import."""
    bad = tmp_path / 'bad.py'
    bad.write_text('"""Doc."""\nimport os\nx = 1\nimport sys\n' + 'y = "' + 'a' * 130 + '"\n')
    p = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--config', str(CONFIG), '--output-format',
                        'concise', '--no-cache', str(bad)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 1
    for code in ('F401', 'E402', 'E501'):
        assert code in p.stdout
