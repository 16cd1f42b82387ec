"""HTTP to peridynd over the standard library's http.client: one connection per request, so
that a server restart between two calls costs nothing but the next connect."""

from __future__ import annotations

import http.client
import json
import socket
import urllib.parse
from dataclasses import dataclass
from email.message import Message
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

from .errors import ProblemError, ServerUnavailable

USER_AGENT = "peridyn-client-python"


@dataclass
class Response:
    """A finished response: status, headers and the whole body."""

    status: int
    headers: Message
    body: bytes

    def json(self) -> Any:
        return json.loads(self.body.decode("utf-8"))

    def text(self) -> str:
        return self.body.decode("utf-8", errors="replace")


class Transport:
    """Sends requests to one server with one bearer token."""

    def __init__(self, url: str, token: str, timeout_s: float) -> None:
        parts = urllib.parse.urlsplit(url)
        if parts.scheme not in ("http", "https") or not parts.hostname:
            raise ValueError(f"server url must be http://HOST:PORT or https://..., got {url!r}")
        self.url = url.rstrip("/")
        self.scheme = parts.scheme
        self.host = parts.hostname
        self.port = parts.port
        # A server behind a reverse proxy may live under a path prefix (/peridyn/api/v1/...).
        self.prefix = parts.path.rstrip("/")
        self.token = token
        self.timeout_s = timeout_s

    def connection(self, timeout_s: Optional[float] = None) -> http.client.HTTPConnection:
        cls = http.client.HTTPSConnection if self.scheme == "https" else http.client.HTTPConnection
        return cls(self.host, self.port, timeout=timeout_s or self.timeout_s)

    def target(self, path: str, query: Optional[Mapping[str, Any]] = None) -> str:
        target = self.prefix + path
        if query:
            pairs = [(k, _query_value(v)) for k, v in query.items() if v is not None]
            if pairs:
                target += "?" + urllib.parse.urlencode(pairs)
        return target

    def headers(self, extra: Optional[Mapping[str, str]] = None) -> Dict[str, str]:
        headers = {"User-Agent": USER_AGENT}
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        headers.update(extra or {})
        return headers

    def request(
        self,
        method: str,
        path: str,
        *,
        query: Optional[Mapping[str, Any]] = None,
        body: Any = None,
        headers: Optional[Mapping[str, str]] = None,
        accept: str = "application/json",
        ok: Sequence[int] = (200,),
    ) -> Response:
        """Send one request and read the whole answer; a status outside ``ok`` raises
        :class:`ProblemError` with the server's problem document."""
        target = self.target(path, query)
        all_headers = self.headers({"Accept": accept, **(headers or {})})
        payload: Optional[bytes] = None
        if body is not None:
            try:
                payload = json.dumps(body, allow_nan=False).encode("utf-8")
            except ValueError as e:  # NaN or infinity: JSON has no such numbers
                raise ValueError(f"{method} {path}: the body is not valid JSON: {e}") from None
            all_headers["Content-Type"] = "application/json"
        conn = self.connection()
        try:
            conn.request(method, target, body=payload, headers=all_headers)
            raw = conn.getresponse()
            response = Response(raw.status, raw.headers, raw.read())
        except (OSError, http.client.HTTPException) as e:
            raise ServerUnavailable(f"{method} {self.url}{path}: {describe(e)}") from e
        finally:
            conn.close()
        if response.status not in ok:
            raise ProblemError.from_response(
                response.status,
                http.client.responses.get(response.status, ""),
                response.headers.get("Content-Type", ""),
                response.body,
                method,
                self.prefix + path,
            )
        return response

    def open_stream(
        self, path: str, headers: Mapping[str, str], timeout_s: float
    ) -> Tuple[http.client.HTTPResponse, socket.socket]:
        """Open a Server-Sent Events stream. The caller reads and closes the response; the
        socket is returned to change its read time-out as a deadline nears (the response of a
        connection that closes after it owns the socket, and the connection forgets it)."""
        conn = self.connection(timeout_s)
        try:
            conn.connect()
            sock = conn.sock
            conn.request(
                "GET",
                self.target(path),
                headers=self.headers({"Accept": "text/event-stream", **headers}),
            )
            raw = conn.getresponse()
        except (OSError, http.client.HTTPException) as e:
            conn.close()
            raise ServerUnavailable(f"GET {self.url}{path}: {describe(e)}") from e
        if raw.status != 200:
            try:
                body = raw.read()
            except (OSError, http.client.HTTPException):
                body = b""
            conn.close()
            raise ProblemError.from_response(
                raw.status,
                raw.reason,
                raw.headers.get("Content-Type", ""),
                body,
                "GET",
                self.prefix + path,
            )
        return raw, sock


def _query_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def describe(error: BaseException) -> str:
    """A short text for a network error (its class name when it carries no message)."""
    text = str(error)
    return f"{type(error).__name__}: {text}" if text else type(error).__name__
