"""Instance files (docs/spec.md §4) and solve-result files (docs/spec.md §5): reading and writing.

Every reading error is an :class:`~orderbench.errors.InstanceFileError` whose message names
the file and the field, so the CLI can print one line and exit with status 2.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import stat
import uuid
from pathlib import Path
from typing import Any

from orderbench.errors import InstanceFileError
from orderbench.instance import MAX_AGENTS, Instance

#: Largest file read: a 100,000-agent instance is about 6 MB; solution and result files
#: are smaller.  Anything bigger is refused before it is read into memory.
MAX_FILE_BYTES = 64 * 1024 * 1024

FORMAT = "orderbench.instance"
VERSION = 1


def instance_to_dict(instance: Instance) -> dict[str, Any]:
    """The docs/spec.md §4 document of an instance (keys in a fixed order)."""
    doc: dict[str, Any] = {
        "format": FORMAT,
        "version": VERSION,
        "name": instance.name,
        "positions": instance.positions.tolist(),
        "orientations": instance.orientations.tolist(),
    }
    if instance.meta:
        doc["meta"] = instance.meta
    if instance.reference:
        doc["reference"] = instance.reference
    return doc


def dumps_instance(instance: Instance) -> str:
    """Serialise to the file text: deterministic for the same instance on any machine."""
    return json.dumps(instance_to_dict(instance), allow_nan=False) + "\n"


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write a file so that a crash never leaves it half-written.

    The bytes are exactly ``text`` in UTF-8 (no newline translation, so a file written on
    Windows hashes the same), and the file gets the usual ``0o666 & ~umask`` permissions
    (the temporary file is opened with mode 0o666, which the umask filters, rather than
    with ``mkstemp``'s private 0o600).
    """
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write bytes so that neither a crash nor a power cut leaves the file half-written.

    The data goes to a temporary file in the same folder, is flushed to disk (``fsync``),
    then renamed over the target, and the folder is synced so the rename itself is
    durable: afterwards the file holds either the old bytes or the new ones, never a mix.
    A symlink at the target is replaced, not followed.
    """
    target = Path(path)
    if target.is_dir():  # else the rename's error names the temporary file, not the target
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".{target.name}.{os.getpid()}.{uuid.uuid4().hex}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_directory(target.parent)


def atomic_save_figure(fig: Any, path: str | os.PathLike[str], **savefig_kwargs: Any) -> Path:
    """``fig.savefig`` through :func:`atomic_write_bytes`: a kill mid-write leaves the old
    figure (or none), never a truncated file; the format comes from the file's suffix."""
    import io

    target = Path(path)
    buffer = io.BytesIO()
    fmt = target.suffix.lstrip(".").lower() or None
    fig.savefig(buffer, format=fmt, **savefig_kwargs)
    atomic_write_bytes(target, buffer.getvalue())
    return target


def _fsync_directory(folder: Path) -> None:
    """Make a rename in ``folder`` durable (a no-op where directories cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_instance(instance: Instance, path: str | os.PathLike[str]) -> Path:
    """Write an instance file; returns its path."""
    atomic_write_text(path, dumps_instance(instance))
    return Path(path)


def file_sha256(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _read_regular_file(path: Path) -> bytes:
    """The bytes of a regular file of at most :data:`MAX_FILE_BYTES`.

    Checked before opening: a FIFO would block the open forever and a device such as
    ``/dev/zero`` never ends, so only regular files (through symlinks) are read.
    """
    where = str(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InstanceFileError(where, None, "no such file") from None
    except OSError as exc:
        raise InstanceFileError(where, None, f"cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise InstanceFileError(where, None, "is a directory, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise InstanceFileError(where, None, "is not a regular file (a pipe, socket or device)")
    if info.st_size > MAX_FILE_BYTES:
        raise InstanceFileError(where, None, f"is {info.st_size} bytes, more than the "
                                f"{MAX_FILE_BYTES} bytes an instance or solution file may have")
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InstanceFileError(where, None, f"cannot be read ({exc.strerror})") from None
    if len(data) > MAX_FILE_BYTES:  # grew since the check
        raise InstanceFileError(where, None, f"is more than {MAX_FILE_BYTES} bytes")
    return data


def _load_json(path: Path) -> Any:
    data = _read_regular_file(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InstanceFileError(str(path), None, "not UTF-8 text") from None
    try:
        # NaN / Infinity / -Infinity (which Python's json accepts) become markers, so the
        # field check below can name the field and entry that holds them.
        doc = json.loads(text, parse_constant=_NonFiniteToken, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise InstanceFileError(str(path), None, f"invalid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise InstanceFileError(str(path), None, "invalid JSON (nested too deeply)") from None
    bad = _unencodable_path(doc, "")
    if bad is not None:
        raise InstanceFileError(str(path), bad or None,
                                "holds text that is not valid Unicode (a lone surrogate escape)")
    return doc


#: Integer literals longer than this are not numbers any field could use (float range ends
#: at 309 digits); Python refuses to convert more than 4300 digits at all.
_MAX_INT_DIGITS = 400


def _parse_int(literal: str) -> int | _NonFiniteToken:
    if len(literal.lstrip("-")) > _MAX_INT_DIGITS:
        return _NonFiniteToken(f"{literal[:12]}... ({len(literal)} digits)")
    return int(literal)


def _unencodable_path(value: Any, where: str) -> str | None:
    """Dotted path of the first string (key or value) that UTF-8 cannot encode, or None.

    ``json`` turns an escape such as ``"\\ud800"`` into a lone surrogate, which cannot be
    printed, hashed or stored; the empty path means the top level.
    """
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            return where
        return None
    if isinstance(value, dict):
        for key, item in value.items():
            inner = f"{where}.{key}" if where else str(key)
            if _unencodable_path(key, inner) is not None:
                return where or inner.encode("utf-8", "replace").decode()
            found = _unencodable_path(item, inner)
            if found is not None:
                return found
    elif isinstance(value, list):
        for k, item in enumerate(value):
            found = _unencodable_path(item, f"{where}.{k}" if where else str(k))
            if found is not None:
                return found
    return None


class _NonFiniteToken:
    """A ``NaN``, ``Infinity`` or ``-Infinity`` token of the file (not valid JSON)."""

    __slots__ = ("token",)

    def __init__(self, token: str) -> None:
        self.token = token

    def __repr__(self) -> str:
        return self.token


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        v = float(value)
    except OverflowError:  # an integer literal beyond float range
        return None
    return v if math.isfinite(v) else None


def _non_finite_path(value: Any, where: str) -> str | None:
    """Dotted path of the first non-finite number inside ``value``, or None."""
    if isinstance(value, _NonFiniteToken) or (isinstance(value, float) and not math.isfinite(value)):
        return where
    if isinstance(value, dict):
        items: Any = value.items()
    elif isinstance(value, list):
        items = enumerate(value)
    else:
        return None
    for key, item in items:
        found = _non_finite_path(item, f"{where}.{key}")
        if found:
            return found
    return None


def _parse_orientations(path: Path, raw: Any) -> list[float]:
    if not isinstance(raw, list):
        raise InstanceFileError(str(path), "orientations", f"must be a list of numbers, got {type(raw).__name__}")
    out = []
    for k, v in enumerate(raw):
        x = _number(v)
        if x is None:
            raise InstanceFileError(str(path), "orientations", f"entry {k} is {v!r}, not a finite number")
        out.append(x)
    if not out:
        raise InstanceFileError(str(path), "orientations", "is empty: an instance needs n >= 1 agents")
    return out


def _check_size(path: Path, raw: Any) -> None:
    """Refuse more agents than :data:`MAX_AGENTS` before any array is built."""
    if isinstance(raw, list) and len(raw) > MAX_AGENTS:
        raise InstanceFileError(str(path), "orientations", f"has {len(raw)} agents, more than "
                                f"the {MAX_AGENTS} supported")


def _parse_positions(path: Path, raw: Any, n: int) -> list[list[float]]:
    if not isinstance(raw, list):
        raise InstanceFileError(str(path), "positions", f"must be a list of [x, y] pairs, got {type(raw).__name__}")
    if len(raw) != n:
        raise InstanceFileError(str(path), "positions", f"has {len(raw)} rows but orientations has {n} (shape must be n x 2)")
    out = []
    for k, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != 2:
            raise InstanceFileError(str(path), "positions", f"row {k} is {row!r}, not an [x, y] pair")
        xy = [_number(v) for v in row]
        if xy[0] is None or xy[1] is None:
            raise InstanceFileError(str(path), "positions", f"row {k} is {row!r}: not finite numbers")
        out.append(xy)  # type: ignore[arg-type]
    return out


def instance_from_dict(doc: Any, path: str | os.PathLike[str] = "<memory>") -> Instance:
    """Validate a parsed docs/spec.md §4 document and build the instance."""
    p = Path(path)
    if not isinstance(doc, dict):
        raise InstanceFileError(str(p), None, "the top level must be a JSON object")
    fmt = doc.get("format", FORMAT)
    if fmt != FORMAT:
        raise InstanceFileError(str(p), "format", f"unknown format {fmt!r} (expected {FORMAT!r})")
    version = doc.get("version", VERSION)
    if version != VERSION or isinstance(version, bool):
        raise InstanceFileError(str(p), "version", f"unsupported version {version!r} (this reader knows {VERSION})")
    for required in ("orientations", "positions"):
        if required not in doc:
            raise InstanceFileError(str(p), required, "is missing")
    _check_size(p, doc["orientations"])
    orientations = _parse_orientations(p, doc["orientations"])
    positions = _parse_positions(p, doc["positions"], len(orientations))
    name = doc.get("name", p.stem)
    if not isinstance(name, str) or not name:
        raise InstanceFileError(str(p), "name", f"must be a non-empty string, got {name!r}")
    meta = doc.get("meta", {})
    if not isinstance(meta, dict):
        raise InstanceFileError(str(p), "meta", "must be a JSON object")
    reference = doc.get("reference", {})
    if not isinstance(reference, dict):
        raise InstanceFileError(str(p), "reference", "must be a JSON object")
    for key, value in (("meta", meta), ("reference", reference)):
        bad = _non_finite_path(value, key)
        if bad:
            raise InstanceFileError(str(p), bad, "is not a finite number (NaN and Infinity are not JSON)")
    try:
        return Instance.from_arrays(positions, orientations, name=name, meta=meta, reference=reference)
    except ValueError as exc:  # magnitudes beyond the model's range; the message names the field
        text = str(exc)
        field = next((f for f in ("positions", "orientations", "name") if text.startswith(f)),
                     None)
        raise InstanceFileError(str(p), field, text[len(field):].lstrip() if field else text) from None


def read_instance(path: str | os.PathLike[str]) -> Instance:
    """Read and validate an instance file (docs/spec.md §4).

    Raises
    ------
    InstanceFileError
        Invalid JSON, missing or wrongly shaped arrays, NaN/inf, n < 1, unknown format or
        version; the message names the file and the field.
    """
    p = Path(path)
    return instance_from_dict(_load_json(p), p)


def read_solution_document(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A solve-result file (docs/spec.md §5) as a dict whose ``meetings`` is present and not null.

    A bare JSON list of meetings is accepted too and returned as ``{"meetings": list}``.
    The meetings themselves are not validated here: the verifier judges them.

    Raises
    ------
    InstanceFileError
        Unreadable file, invalid JSON, a top level that is neither object nor list, or a
        missing / null ``meetings`` field.
    """
    p = Path(path)
    doc = _load_json(p)
    if isinstance(doc, list):
        return {"meetings": doc}
    if not isinstance(doc, dict):
        raise InstanceFileError(str(p), None, "the top level must be a JSON object (or a list of meetings)")
    if "meetings" not in doc:
        raise InstanceFileError(str(p), "meetings", "is missing")
    if doc["meetings"] is None:
        raise InstanceFileError(str(p), "meetings", f"is null (the result's status is {doc.get('status')!r})")
    return doc


def read_solution_meetings(path: str | os.PathLike[str]) -> Any:
    """The ``meetings`` of a solve-result file (docs/spec.md §5), unvalidated (the verifier judges)."""
    return read_solution_document(path)["meetings"]
