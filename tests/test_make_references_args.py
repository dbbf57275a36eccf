"""instances/make_references.py refuses bad arguments with one line, before touching a file."""

from __future__ import annotations

import hashlib
import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "instances" / "make_references.py"
FOLDER = REPO / "instances" / "standard"


def _load_script():
    spec = importlib.util.spec_from_file_location("make_references_under_test", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _digest(folder: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(folder.iterdir()):
        if path.is_file():
            h.update(path.name.encode() + path.read_bytes())
    return h.hexdigest()


@pytest.mark.parametrize(("argv", "message"), [
    (["--n", "200..50"], "--n: the range '200..50' is empty"),
    (["--n", "abc"], "--n: 'abc' is not a size"),
    (["--heuristic", "gtsp:seeds=x"], "--heuristic: heuristic 'gtsp:seeds=x'"),
    (["--family", "nosuch"], "--family: no family 'nosuch'"),
])
def test_bad_arguments_exit_2_with_one_line_and_write_nothing(argv, message, capsys):
    before = _digest(FOLDER)
    with pytest.raises(SystemExit) as exc:
        _load_script().main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert _digest(FOLDER) == before
