"""Following an event stream until a run finishes, through dropped connections and server
restarts, within an optional deadline."""

from __future__ import annotations

import http.client
import time
from typing import Callable, Dict, Optional

from ._http import Transport
from ._sse import HEARTBEAT, Event, StreamState, read_events
from .errors import ProblemError, ServerUnavailable, WaitTimeout

# Statuses that say "not now" rather than "no": a proxy in front of a restarting server, or a
# server at its connection limit.
_RETRY_STATUSES = (502, 503, 504)


class Deadline:
    def __init__(self, timeout_s: Optional[float]) -> None:
        if timeout_s is not None and timeout_s < 0:
            raise ValueError(f"timeout must be >= 0 seconds or None, got {timeout_s}")
        self.timeout_s = timeout_s
        self._end = None if timeout_s is None else time.monotonic() + timeout_s

    def remaining(self) -> Optional[float]:
        return None if self._end is None else max(0.0, self._end - time.monotonic())

    def expired(self) -> bool:
        return self._end is not None and time.monotonic() >= self._end

    def bound(self, seconds: float) -> float:
        left = self.remaining()
        return seconds if left is None else max(0.05, min(seconds, left))


class Backoff:
    """Delays between reconnection attempts: 0.2 s doubling to 5 s, or the server's ``retry``."""

    def __init__(self, first_s: float = 0.2, most_s: float = 5.0) -> None:
        self.first_s, self.most_s = first_s, most_s
        self.next_s = first_s

    def reset(self) -> None:
        self.next_s = self.first_s

    def sleep(self, deadline: Deadline, hint_ms: Optional[int] = None) -> None:
        delay = self.next_s
        if hint_ms is not None:
            delay = min(delay, hint_ms / 1000.0)
        left = deadline.remaining()
        time.sleep(delay if left is None else min(delay, left))
        self.next_s = min(self.most_s, self.next_s * 2)


def follow(
    transport: Transport,
    path: str,
    *,
    refresh: Callable[[], bool],
    on_event: Callable[[Event], bool],
    headers: Callable[[StreamState], Dict[str, str]],
    deadline: Deadline,
    idle_timeout_s: float,
    timed_out: Callable[[], WaitTimeout],
    stream_state: Optional[StreamState] = None,
) -> None:
    """Loop: ``refresh()`` (True: finished, return), then read the stream at ``path``, handing
    each event to ``on_event`` (True: finished, refresh and return). A connection that drops,
    goes quiet for ``idle_timeout_s`` (the server sends a heartbeat every 15 s by default) or
    cannot be made is retried with backoff; a server that restarts keeps its event ids, so a
    job's stream resumes after the last event seen (``Last-Event-ID``). Raises the error
    ``timed_out()`` gives once the deadline passes, and any refusal (401, 403, 404) at once."""
    state = stream_state or StreamState()
    backoff = Backoff()
    while True:
        try:
            if refresh():
                return
            if deadline.expired():  # after the refresh: timeout=0 asks "finished yet?" once
                raise timed_out()
            response, sock = transport.open_stream(
                path, headers(state), deadline.bound(idle_timeout_s)
            )
        except (ServerUnavailable, ProblemError) as e:
            if isinstance(e, ProblemError) and e.status not in _RETRY_STATUSES:
                raise
            if deadline.expired():
                raise timed_out() from e
            backoff.sleep(deadline, state.retry_ms)
            continue
        delivered = False
        finished = False
        try:
            for event in read_events(response, state):  # type: ignore[arg-type]
                if event.event != HEARTBEAT:
                    delivered = delivered or event.event != "end"
                    if on_event(event):
                        finished = True
                        break
                if deadline.expired():
                    break
                sock.settimeout(deadline.bound(idle_timeout_s))
        except (OSError, http.client.HTTPException):
            pass  # dropped, or silent past the idle time-out: connect again
        finally:
            response.close()
            sock.close()
        if finished:
            continue  # the record now says how it ended
        if delivered:
            backoff.reset()
        if deadline.expired():
            raise timed_out()
        backoff.sleep(deadline, state.retry_ms)
