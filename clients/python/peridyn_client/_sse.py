"""A Server-Sent Events reader (the WHATWG event-stream format) over a file-like response."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, BinaryIO, Iterator, Optional


@dataclass
class Event:
    """One dispatched event: its type, its data and, for stored events, its id."""

    event: str
    data: str
    id: Optional[str] = None

    def json(self) -> Any:
        return json.loads(self.data) if self.data else None


@dataclass
class StreamState:
    """What a reader learns beyond the events: the id to resume from and the retry delay."""

    last_event_id: Optional[str] = None
    retry_ms: Optional[int] = None


HEARTBEAT = ""
"""The type of the pseudo-event a comment line (the server's ``: heartbeat``) yields."""


def read_events(stream: BinaryIO, state: StreamState) -> Iterator[Event]:
    """Yield events until the stream ends. A comment line yields an event of type
    :data:`HEARTBEAT`: it carries nothing, but tells the reader the connection is alive, and
    gives it a moment to look at its clock while a job is quiet."""
    kind = ""
    data: list[str] = []
    event_id: Optional[str] = None
    while True:
        raw = stream.readline()
        if not raw:
            return  # the server closed the stream; a half-received event is not dispatched
        line = raw.decode("utf-8", errors="replace").rstrip("\n").rstrip("\r")
        if not line:
            if data or kind:
                yield Event(kind or "message", "\n".join(data), event_id)
            kind, data, event_id = "", [], None
            continue
        if line.startswith(":"):
            yield Event(HEARTBEAT, line[1:].strip())
            continue
        field, _, value = line.partition(":")
        if value.startswith(" "):
            value = value[1:]
        if field == "data":
            data.append(value)
        elif field == "event":
            kind = value
        elif field == "id" and "\0" not in value:
            event_id = value
            state.last_event_id = value
        elif field == "retry" and value.isdigit():
            state.retry_ms = int(value)
