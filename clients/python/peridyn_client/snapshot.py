"""A job's damage snapshots: the server's binary snapshot (``PDSNAP01``) and the reference
positions read from its VTU file.

The binary blob (``GET /api/v1/jobs/{id}/snapshots/{index}``) is, little-endian:
``"PDSNAP01"``, u64 particles, i64 step, f64 time_s, i32 stage_index, u32 0,
f32 damage[particles], f32 displacement[3 * particles] (x y z interleaved, m).
It does not repeat the particles' reference positions, which are the same in every snapshot
of a job; those come once per job from a VTU file (``Points``, Float64, raw appended data).
"""

from __future__ import annotations

import struct
import sys
import xml.etree.ElementTree as ElementTree
from array import array
from dataclasses import dataclass
from typing import Any, List, Sequence, Tuple

from .errors import PeridynError

MAGIC = b"PDSNAP01"
_HEADER = struct.Struct("<8sQqdiI")


@dataclass
class Snapshot:
    """One snapshot of a job.

    ``positions`` are the reference positions (m) and ``displacement`` the displacement (m),
    each one row of x, y, z per particle; ``damage`` is each particle's fraction of broken
    bonds (0 to 1). With NumPy these are arrays of shape (particles, 3) and (particles,)
    (float64 positions, float32 displacement and damage, as stored); without, lists.
    """

    job_id: int
    index: int
    step: int
    time_s: float
    stage_index: int
    particles: int
    positions: Any
    displacement: Any
    damage: Any

    @property
    def deformed(self) -> Any:
        """Current positions: reference positions plus displacement (m)."""
        if hasattr(self.positions, "shape"):
            return self.positions + self.displacement
        pairs = zip(self.positions, self.displacement)
        return [tuple(p + u for p, u in zip(x, d)) for x, d in pairs]


def _floats(data: bytes, code: str) -> "array[float]":
    values = array(code)
    values.frombytes(data)
    if sys.byteorder != "little":
        values.byteswap()
    return values


def decode_snapshot(blob: bytes, what: str) -> Tuple[int, int, float, int, bytes, bytes]:
    """(particles, step, time_s, stage_index, damage bytes, displacement bytes) of a blob;
    a blob of another format or length raises with ``what`` (the snapshot's URL) named."""
    if len(blob) < _HEADER.size:
        raise PeridynError(f"{what}: {len(blob)} bytes is shorter than a snapshot header")
    magic, n, step, time_s, stage, _reserved = _HEADER.unpack_from(blob)
    if magic != MAGIC:
        raise PeridynError(f"{what}: not a PDSNAP01 snapshot (starts {magic!r})")
    expected = _HEADER.size + 4 * n + 12 * n
    if len(blob) != expected:
        raise PeridynError(f"{what}: {len(blob)} bytes, a snapshot of {n} particles has {expected}")
    damage_end = _HEADER.size + 4 * n
    return n, step, time_s, stage, blob[_HEADER.size : damage_end], blob[damage_end:]


def vtu_points(vtu: bytes, what: str) -> bytes:
    """The raw little-endian Float64 x y z triples of a VTU file's ``Points`` (as the core's
    write_vtu writes them: appended raw data, UInt64 byte-count headers)."""
    marker = vtu.find(b"<AppendedData")
    start = vtu.find(b">", marker) + 1 if marker >= 0 else -1
    underscore = vtu.find(b"_", start) if start > 0 else -1
    if underscore < 0:
        raise PeridynError(f"{what}: no raw appended data in the VTU file")
    # The XML before the appended data, closed, is a well-formed document.
    head = vtu[:marker].decode("utf-8") + "</VTKFile>"
    try:
        root = ElementTree.fromstring(head)
    except ElementTree.ParseError as e:
        raise PeridynError(f"{what}: VTU header is not XML: {e}") from None
    points = root.find("./UnstructuredGrid/Piece/Points/DataArray")
    if points is None or points.get("type") != "Float64" or points.get("format") != "appended":
        raise PeridynError(f"{what}: the VTU file has no appended Float64 Points array")
    if root.get("header_type") != "UInt64" or root.get("byte_order") != "LittleEndian":
        raise PeridynError(f"{what}: expected a LittleEndian VTU file with UInt64 headers")
    at = underscore + 1 + int(points.get("offset", "0"))
    (size,) = struct.unpack_from("<Q", vtu, at)
    data = vtu[at + 8 : at + 8 + size]
    if len(data) != size or size % 24:
        raise PeridynError(f"{what}: the Points array is cut short ({len(data)} of {size} bytes)")
    return data


def _triples(values: Sequence[float]) -> List[Tuple[float, float, float]]:
    return [(values[i], values[i + 1], values[i + 2]) for i in range(0, len(values), 3)]


def make_snapshot(
    job_id: int, index: int, blob: bytes, points: bytes, fmt: str, what: str
) -> Snapshot:
    """A :class:`Snapshot` from a binary snapshot and its job's reference positions, as NumPy
    arrays (``fmt == "numpy"``) or lists (``"lists"``)."""
    n, step, time_s, stage, damage, displacement = decode_snapshot(blob, what)
    if len(points) != 24 * n:
        raise PeridynError(
            f"{what}: the snapshot has {n} particles, the job's body {len(points) // 24}"
        )
    if fmt == "numpy":
        import numpy as np

        return Snapshot(
            job_id, index, step, time_s, stage, n,
            np.frombuffer(points, dtype="<f8").reshape(n, 3).astype(np.float64),
            np.frombuffer(displacement, dtype="<f4").reshape(n, 3).astype(np.float32),
            np.frombuffer(damage, dtype="<f4").astype(np.float32),
        )  # fmt: skip
    return Snapshot(
        job_id, index, step, time_s, stage, n,
        _triples(_floats(points, "d")),
        _triples(_floats(displacement, "f")),
        list(_floats(damage, "f")),
    )  # fmt: skip
