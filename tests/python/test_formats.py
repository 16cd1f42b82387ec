"""The client's readers of the server's formats, on hand-made inputs: event streams, problem
documents, snapshot blobs, column units."""

from __future__ import annotations

import io
import struct

import pytest

from peridyn_client import PeridynError, ProblemError, unit_of
from peridyn_client._progress import ProgressBar
from peridyn_client._sse import StreamState, read_events
from peridyn_client.snapshot import decode_snapshot, make_snapshot


def test_event_stream_fields_comments_and_ids():
    text = (
        b"retry: 2000\n\n"
        b": heartbeat\n\n"
        b"id: 7\r\nevent: state\r\ndata: {\"state\": \"running\"}\r\n\r\n"
        b"event: end\ndata: {\"reason\":\n"  # no id: the last id stays 7
        b"data: \"job finished\"}\n\n"
        b"event: cut\ndata: never dispatched"  # the stream ends inside an event
    )
    state = StreamState()
    events = list(read_events(io.BytesIO(text), state))
    assert [(e.event, e.id) for e in events] == [("", None), ("state", "7"), ("end", None)]
    assert events[0].data == "heartbeat"  # a comment: the connection is alive
    assert events[1].json() == {"state": "running"}
    assert events[2].json() == {"reason": "job finished"}
    assert (state.last_event_id, state.retry_ms) == ("7", 2000)


def test_problem_document_and_plain_error_bodies():
    body = (
        b'{"type":"about:blank","title":"Unprocessable Entity","status":422,'
        b'"detail":"the case is invalid: 1 error(s)",'
        b'"errors":[{"path":"/material/E","message":"must be > 0","member":2}]}'
    )
    e = ProblemError.from_response(422, "", "application/problem+json", body, "POST", "/jobs")
    assert (e.status, e.detail) == (422, "the case is invalid: 1 error(s)")
    assert e.paths == ["/material/E"]
    assert e.errors[0].member == 2
    assert "member 2: /material/E: must be > 0" in str(e)
    plain = ProblemError.from_response(502, "Bad Gateway", "text/html", b"<h1>down</h1>", "GET", "")
    assert (plain.status, plain.detail, plain.errors) == (502, "<h1>down</h1>", [])


def _blob(damage, displacement, step=40, time_s=1.5e-4, stage=0):
    n = len(damage)
    head = struct.pack("<8sQqdiI", b"PDSNAP01", n, step, time_s, stage, 0)
    return head + struct.pack(f"<{n}f", *damage) + struct.pack(f"<{3 * n}f", *displacement)


def test_snapshot_blob_with_positions():
    blob = _blob([0.0, 0.25], [1.0, 2.0, 3.0, -1.0, -2.0, -3.0])
    points = struct.pack("<6d", 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    s = make_snapshot(5, 3, blob, points, "lists", "test")
    assert (s.job_id, s.index, s.step, s.time_s, s.particles) == (5, 3, 40, 1.5e-4, 2)
    assert s.damage == [0.0, 0.25]
    assert s.displacement == [(1.0, 2.0, 3.0), (-1.0, -2.0, -3.0)]
    assert s.positions == [(0.1, 0.2, 0.3), (0.4, 0.5, 0.6)]
    assert s.deformed[1] == pytest.approx((0.4 - 1.0, 0.5 - 2.0, 0.6 - 3.0))


def test_damaged_snapshot_blobs_raise_with_their_source():
    good = _blob([0.5], [0.0, 0.0, 0.0])
    with pytest.raises(PeridynError, match="snap/1: not a PDSNAP01"):
        decode_snapshot(b"XXXXXXXX" + good[8:], "snap/1")
    with pytest.raises(PeridynError, match="snap/1: 51 bytes, a snapshot of 1 particles has 56"):
        decode_snapshot(good[:-5], "snap/1")
    with pytest.raises(PeridynError, match="1 particles, the job's body 2"):
        make_snapshot(1, 0, good, bytes(48), "lists", "snap/1")


def test_units_from_column_names():
    names = ("pull_force_N", "time_s", "delta_y_mm", "broken_bonds", "step")
    assert [unit_of(c) for c in names] == ["N", "s", "mm", "", ""]
    assert unit_of("rate_m_per_s") == "m/s" and unit_of("mts_kink_angle_deg") == "deg"


def test_progress_bar_draws_on_a_terminal_only():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    tty = Terminal()
    bar = ProgressBar("job 1 smoke", True, tty)
    bar.update(0.5, "running step 10", force=True)
    bar.update(1.0, "succeeded", force=True)
    bar.close()
    drawn = tty.getvalue().split("\r")[1:]
    assert drawn[0].startswith("job 1 smoke [##############..............]  50.0% running step 10")
    assert drawn[1].rstrip(" \n").endswith("100.0% succeeded") and tty.getvalue().endswith("\n")
    assert len(drawn[1].rstrip("\n")) >= len(drawn[0])  # the longer line is wiped
    pipe = io.StringIO()
    quiet = ProgressBar("job 1 smoke", True, pipe)
    quiet.update(0.5, "running", force=True)
    quiet.close()
    assert pipe.getvalue() == ""
