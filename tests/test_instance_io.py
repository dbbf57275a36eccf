"""Instance files (docs/spec.md §4): writing, reading back, and every kind of bad file."""

from __future__ import annotations

import hashlib
import json
import math
import os
import stat

import numpy as np
import pytest

from orderbench import instance_io
from orderbench.errors import InstanceFileError
from orderbench.generate import generate
from orderbench.instance import Instance
from orderbench.instance_io import (
    FORMAT,
    VERSION,
    dumps_instance,
    file_sha256,
    instance_from_dict,
    read_instance,
    read_solution_document,
    read_solution_meetings,
    write_instance,
)
from tests.bad_instance_files import BAD_FILES, GOOD


def test_round_trip_keeps_every_bit(tmp_path):
    """Writing and reading back gives bitwise-equal arrays and the same name/meta/reference."""
    inst = generate("near-parallel", 9, 4)
    inst = Instance(inst.positions, inst.orientations, name=inst.name, meta=inst.meta,
                    reference={"propagation": {"value": 1.5, "bound": 1.25, "source": "test"}})
    path = write_instance(inst, tmp_path / "sub" / "x.json")
    back = read_instance(path)
    np.testing.assert_array_equal(back.positions, inst.positions)
    np.testing.assert_array_equal(back.orientations, inst.orientations)
    assert (back.name, back.meta, back.reference) == (inst.name, inst.meta, inst.reference)
    assert back.content_sha256() == inst.content_sha256()


def test_file_bytes_are_the_canonical_text(tmp_path):
    """The file is exactly dumps_instance's UTF-8 text with '\\n' line ends, keys in order."""
    inst = generate("uniform", 4, 1)
    path = write_instance(inst, tmp_path / "u.json")
    raw = path.read_bytes()
    assert raw == dumps_instance(inst).encode("utf-8")
    assert raw.endswith(b"}\n") and b"\r" not in raw
    assert list(json.loads(raw)) == ["format", "version", "name", "positions", "orientations", "meta"]
    assert json.loads(raw)["format"] == FORMAT and json.loads(raw)["version"] == VERSION
    assert file_sha256(path) == hashlib.sha256(raw).hexdigest()


def test_written_file_has_normal_permissions_and_no_temp_left(tmp_path):
    """The atomic write leaves one file, readable as umask allows (not 0600 like a temp)."""
    path = write_instance(generate("ring", 4, 0), tmp_path / "r.json")
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask


def test_optional_fields_default_and_unknown_fields_are_ignored(tmp_path):
    """Only the arrays are required; the name defaults to the file stem; extras are ignored."""
    path = tmp_path / "bare.json"
    path.write_text('{"positions": [[0, 0], [1, 0]], "orientations": [0, 1], "colour": "red"}')
    inst = read_instance(path)
    assert inst.name == "bare" and inst.n == 2 and inst.meta == {} and inst.reference == {}


def test_utf8_bom_is_accepted(tmp_path):
    """A UTF-8 byte-order mark (as some editors write) does not make the file invalid."""
    path = tmp_path / "bom.json"
    path.write_bytes(b"\xef\xbb\xbf{" + GOOD.encode() + b"}")
    assert read_instance(path).n == 2


@pytest.mark.parametrize("text, field, words", BAD_FILES)
def test_bad_file_raises_naming_file_and_field(tmp_path, text, field, words):
    """Each kind of bad file raises InstanceFileError with the path, field and the problem."""
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(InstanceFileError) as err:
        read_instance(path)
    assert err.value.field == field
    assert err.value.path == str(path)
    message = str(err.value)
    assert message.startswith(str(path))
    assert words in message
    if field:
        assert f"field '{field}'" in message
    assert "\n" not in message


def test_unreadable_paths(tmp_path):
    """A missing file, a directory and non-UTF-8 bytes are reported, not raised raw."""
    with pytest.raises(InstanceFileError, match="no such file"):
        read_instance(tmp_path / "missing.json")
    with pytest.raises(InstanceFileError, match="directory"):
        read_instance(tmp_path)
    binary = tmp_path / "bin.json"
    binary.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(InstanceFileError, match="not UTF-8"):
        read_instance(binary)


def test_special_files_are_refused_without_blocking(tmp_path):
    """A FIFO named x.json and a link to /dev/zero are refused at once, not read forever."""
    fifo = tmp_path / "x.json"
    os.mkfifo(fifo)
    with pytest.raises(InstanceFileError, match="not a regular file"):
        read_instance(fifo)
    with pytest.raises(InstanceFileError, match="not a regular file"):
        read_solution_document(fifo)
    zero = tmp_path / "zero.json"
    zero.symlink_to("/dev/zero")
    with pytest.raises(InstanceFileError, match="not a regular file"):
        read_instance(zero)


def test_oversized_file_is_refused_before_reading(tmp_path, monkeypatch):
    """A file over the size cap is refused from its size alone."""
    monkeypatch.setattr(instance_io, "MAX_FILE_BYTES", 100)
    big = tmp_path / "big.json"
    big.write_text("{" + " " * 200 + "}")
    with pytest.raises(InstanceFileError, match="more than the 100 bytes"):
        read_instance(big)


def test_more_agents_than_supported_is_a_field_error(tmp_path, monkeypatch):
    """n above MAX_AGENTS names the field before any array is built (info used to crash)."""
    monkeypatch.setattr(instance_io, "MAX_AGENTS", 3)
    p = tmp_path / "many.json"
    p.write_text('{"positions": [[0,0],[1,0],[2,0],[3,0]], "orientations": [0,1,2,3]}')
    with pytest.raises(InstanceFileError, match="field 'orientations': has 4 agents, more than"):
        read_instance(p)


def test_writes_are_synced_to_disk(tmp_path, monkeypatch):
    """The data is fsync'ed before the rename and the folder after it."""
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(instance_io.os, "fsync", lambda fd: (synced.append(fd), real_fsync(fd)))
    instance_io.atomic_write_text(tmp_path / "a.json", "{}\n")
    assert len(synced) == 2 and (tmp_path / "a.json").read_text() == "{}\n"


def test_a_symlink_at_the_target_is_replaced_not_followed(tmp_path):
    """Writing over a planted symlink leaves the file it pointed to untouched."""
    outside = tmp_path / "outside.txt"
    outside.write_text("keep")
    link = tmp_path / "out" / "a.json"
    link.parent.mkdir()
    link.symlink_to(outside)
    instance_io.atomic_write_text(link, "new")
    assert outside.read_text() == "keep" and not link.is_symlink() and link.read_text() == "new"


def test_instance_from_dict_in_memory():
    """A parsed document can be validated without a file; errors name '<memory>'."""
    inst = instance_from_dict({"positions": [[0, 0]], "orientations": [math.pi]})
    assert inst.n == 1
    with pytest.raises(InstanceFileError, match="<memory>: field 'orientations'"):
        instance_from_dict({"positions": [[0, 0]]})


def test_solution_documents(tmp_path):
    """A docs/spec.md §5 result or a bare list gives the meetings; missing/null meetings are errors."""
    res = tmp_path / "res.json"
    res.write_text('{"problem": "propagation", "meetings": [[0, 1]], "cost": 1.0}')
    assert read_solution_meetings(res) == [[0, 1]]
    assert read_solution_document(res)["problem"] == "propagation"
    bare = tmp_path / "bare.json"
    bare.write_text("[[0, 2], [0, 1]]")
    assert read_solution_document(bare) == {"meetings": [[0, 2], [0, 1]]}
    for text, words in [('{"status": "timeout", "meetings": null}', "is null"),
                        ('{"cost": 1}', "field 'meetings': is missing"),
                        ("7", "top level"), ("{oops", "invalid JSON")]:
        res.write_text(text)
        with pytest.raises(InstanceFileError, match=words):
            read_solution_meetings(res)
