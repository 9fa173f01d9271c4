"""Reading MATLAB ``.mat`` files (GraspNet-1Billion ``meta/*.mat``) safely.

``scipy.io.loadmat`` trusts the element tags of a v5 file: a corrupt data-type tag makes it
index past a C table and crash the interpreter (a segmentation fault, scipy 1.17). So the tags
are walked here first — every element's type must be a MAT v5 type and its size must fit
inside its parent — and only a file that passes goes to scipy.

MAT v5 layout (MathWorks, "MAT-File Format"): a 128-byte header (text, subsystem offset,
version, endian indicator ``IM``/``MI``), then elements, each an 8-byte tag
``(type uint32, size uint32)`` and its data padded to 8 bytes; a *small* element packs type and
size into the first 4 bytes (size in the upper 16 bits) and its data into the next 4.
``miMATRIX`` (14) holds sub-elements, ``miCOMPRESSED`` (15) holds zlib-compressed elements.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from transgrasp.core.errors import InputError

__all__ = ["load_mat"]

_MI_INT8, _MI_INT32, _MI_UINT32, _MI_MATRIX, _MI_COMPRESSED = 1, 5, 6, 14, 15
#: miINT8 .. miDOUBLE (1-7, 9), miINT64, miUINT64 (12, 13), miUTF8/16/32 (16-18): what scipy reads as numbers.
_NUMERIC_TYPES = frozenset({1, 2, 3, 4, 5, 6, 7, 9, 12, 13, 16, 17, 18})
_MI_TYPES = _NUMERIC_TYPES | {_MI_MATRIX, _MI_COMPRESSED}
_MX_CELL, _MX_STRUCT, _MX_OBJECT, _MX_CHAR, _MX_SPARSE, _MX_FUNCTION, _MX_OPAQUE = 1, 2, 3, 4, 5, 16, 17
_NUMERIC_CLASSES = frozenset(range(6, 16))  # mxDOUBLE .. mxUINT64
_ITEM_BYTES = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8, 16: 1, 17: 2, 18: 4}
_MAX_EMPTY_STRUCTS = 1 << 16  # a struct array with no fields still costs scipy one loop step per entry
#: A GraspNet meta file is a few kB; decompressing more than this is a corrupt or hostile file.
_MAX_DECOMPRESSED_BYTES = 64 << 20
_MAX_DEPTH = 32  # nesting of cells/structs a metadata file never approaches


def load_mat(path: str | Path) -> dict[str, Any]:
    """The variables of a MATLAB v4/v5/v7 ``.mat`` file; a missing or corrupt file raises :class:`InputError`."""
    from scipy.io import loadmat

    path = Path(path)
    if not path.is_file():
        raise InputError(f"file not found: {path}")
    hint = "give a MATLAB v5/v7 .mat (e.g. GraspNet-1Billion's meta/*.mat)"
    data = path.read_bytes()
    if _is_v5(data):
        endian = "<" if data[126:128] == b"IM" else ">"  # as scipy decides it
        try:
            _check_elements(data, 128, len(data), endian, padded=False, depth=0)
        except (struct.error, zlib.error, ValueError) as exc:
            raise InputError(f"{path}: corrupt MATLAB .mat file ({exc}); {hint}") from exc
    try:
        return dict(loadmat(str(path)))
    except Exception as exc:  # scipy raises many types (MatReadError, ValueError, IndexError, ...) for a bad file
        raise InputError(f"{path}: cannot read as a MATLAB .mat file ({type(exc).__name__}: {exc}); {hint}") from exc


def _is_v5(data: bytes) -> bool:
    """Whether scipy will read ``data`` with its v5 reader (its own test: no zero in the first 4 bytes, major 1)."""
    if len(data) < 128 or 0 in data[:4]:
        return False
    version = data[124:128]
    return version[int(version[2] == ord("I"))] == 1


def _check_elements(data: bytes, start: int, end: int, endian: str, *, padded: bool, depth: int) -> None:
    """Walk the top-level (or decompressed) elements in ``data[start:end]``; ValueError at the first bad one."""
    for mdtype, body, size in _tags(data, start, end, endian, padded=padded):
        if mdtype == _MI_MATRIX:
            _check_matrix(data, body, body + size, endian, depth + 1)
        elif mdtype == _MI_COMPRESSED:
            inflater = zlib.decompressobj()
            inner = inflater.decompress(data[body : body + size], _MAX_DECOMPRESSED_BYTES)
            if inflater.unconsumed_tail:
                raise ValueError(f"a compressed element inflates beyond {_MAX_DECOMPRESSED_BYTES} bytes")
            _check_elements(inner, 0, len(inner), endian, padded=False, depth=depth + 1)
        else:
            raise ValueError(f"top-level element of type {mdtype}; a variable is a matrix (14) or compressed (15)")


def _check_matrix(data: bytes, start: int, end: int, endian: str, depth: int) -> None:
    """One ``miMATRIX``: array flags, dimensions, name, then the parts its class needs — and no more.

    scipy reads a class's parts without looking at the matrix's size, so a complex flag with no
    imaginary part (or a part of a non-numeric type) would make it read the next variable's tag as
    numbers; that is the crash this check prevents.
    """
    if depth > _MAX_DEPTH:
        raise ValueError("matrices nested too deeply")
    parts = list(_tags(data, start, end, endian, padded=True))
    if len(parts) < 3:
        raise ValueError("a matrix without flags, dimensions and name")
    (t_flags, b_flags, s_flags), (t_dims, _, s_dims), (t_name, _, _) = parts[:3]
    if t_flags != _MI_UINT32 or s_flags != 8 or t_dims != _MI_INT32 or s_dims % 4 or t_name != _MI_INT8:
        raise ValueError("a matrix header that is not (uint32 flags, int32 dimensions, int8 name)")
    flags = struct.unpack_from(endian + "I", data, b_flags)[0]
    mclass, is_complex = flags & 0xFF, bool(flags & 0x800)
    dims = struct.unpack_from(f"{endian}{s_dims // 4}i", data, parts[1][1])
    if any(d < 0 for d in dims):
        raise ValueError(f"negative matrix dimensions {dims}")
    n_cells = math.prod(dims)  # scipy allocates this many entries before it reads them
    rest = [t for t, _, _ in parts[3:]]
    numbers = all(t in _NUMERIC_TYPES for t in rest)
    if mclass in _NUMERIC_CLASSES or mclass == _MX_CHAR:
        t_real, _, s_real = parts[3] if len(parts) > 3 else (0, 0, 0)
        stored = s_real // _ITEM_BYTES.get(t_real, 1)  # MATLAB may store doubles as narrower integers
        ok = numbers and len(rest) == (1 if mclass == _MX_CHAR else 1 + is_complex)
        ok = ok and (n_cells <= s_real if mclass == _MX_CHAR else n_cells == stored)  # UTF-8 chars <= bytes
    elif mclass == _MX_SPARSE:
        ok = numbers and len(rest) == 3 + is_complex and len(dims) == 2
    elif mclass == _MX_CELL:
        ok = all(t == _MI_MATRIX for t in rest) and n_cells == len(rest)
    elif mclass in (_MX_STRUCT, _MX_OBJECT):
        head = [_MI_INT8] if mclass == _MX_OBJECT else []  # an object's class name comes first
        fixed = [*head, _MI_INT32, _MI_INT8]  # field-name length, field names
        ok = rest[: len(fixed)] == fixed and all(t == _MI_MATRIX for t in rest[len(fixed) :])
        n_fields = _n_fields(data, endian, parts[3 + len(head)], parts[4 + len(head)]) if ok else 0
        ok = ok and n_cells * n_fields == len(rest) - len(fixed) and n_cells <= _MAX_EMPTY_STRUCTS
    elif mclass in (_MX_FUNCTION, _MX_OPAQUE):
        ok = True
    else:
        raise ValueError(f"unknown matrix class {mclass}")
    if not ok:
        kind = "complex " if is_complex else ""
        raise ValueError(f"a {kind}class-{mclass} matrix of dimensions {dims} with parts of types {rest}")
    for t, body, size in parts[3:]:
        if t == _MI_MATRIX:
            _check_matrix(data, body, body + size, endian, depth + 1)


def _n_fields(data: bytes, endian: str, length_part: tuple[int, int, int], names_part: tuple[int, int, int]) -> int:
    """Number of struct fields: the names' bytes over the (int32) name length."""
    (_, b_len, s_len), (_, _, s_names) = length_part, names_part
    if s_len != 4:
        raise ValueError("a struct's field-name length is not one int32")
    name_len = struct.unpack_from(endian + "i", data, b_len)[0]
    if name_len <= 0:
        raise ValueError(f"a struct's field names are {name_len} bytes long")
    return s_names // name_len


def _tags(data: bytes, start: int, end: int, endian: str, *, padded: bool) -> Iterator[tuple[int, int, int]]:
    """``(type, data offset, size)`` of each element in ``data[start:end]``, sizes checked against ``end``."""
    pos = start
    while pos < end:
        if end - pos < 8:
            if padded:
                return  # padding after the last part of a matrix
            raise ValueError(f"{end - pos} stray bytes at offset {pos}")
        raw_type, size = struct.unpack_from(endian + "II", data, pos)
        if raw_type >> 16:  # small element: size in the upper half of the first word, data in the second
            mdtype, size = raw_type & 0xFFFF, raw_type >> 16
            if mdtype not in _NUMERIC_TYPES or size > 4:
                raise ValueError(f"bad small element (type {mdtype}, {size} bytes) at offset {pos}")
            yield mdtype, pos + 4, size
            pos += 8
            continue
        if raw_type not in _MI_TYPES:
            raise ValueError(f"unknown element type {raw_type} at offset {pos}")
        body = pos + 8
        if size > end - body:
            raise ValueError(f"element at offset {pos} claims {size} bytes, {end - body} are left")
        yield raw_type, body, size
        pos = body + size
        if padded or raw_type not in (_MI_MATRIX, _MI_COMPRESSED):
            pos += -size % 8
