"""The exceptions the client raises.

Every one derives from :class:`PeridynError`, so ``except PeridynError`` catches all of them;
each also derives from the built-in exception a caller would expect (``TimeoutError``,
``ConnectionError``), so code that does not know this package still handles them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional


class PeridynError(Exception):
    """Base class of every error this package raises."""


@dataclass(frozen=True)
class FieldError:
    """One entry of a problem document's ``errors``.

    ``path`` is a JSON Pointer into the submitted case (``/material/E``) for case validation
    errors, or the name of the offending field, header or query parameter. ``member`` is the
    index of a study member when ``path`` points into that member's case.
    """

    path: str
    message: str
    member: Optional[int] = None

    def __str__(self) -> str:
        where = ""
        if self.member is not None and not self.message.startswith(f"member {self.member}"):
            where = f"member {self.member}: "
        return f"{where}{self.path or '(document)'}: {self.message}"


class ProblemError(PeridynError):
    """The server answered with an error status and (usually) an RFC 9457 problem document.

    Attributes:
        status: the HTTP status (422 for an invalid case, 403 for another user's job, ...).
        title: the status's reason phrase as the server sent it.
        detail: the server's one-line explanation.
        errors: the :class:`FieldError` entries, each with its JSON Pointer path and message.
        method, url: the request that failed.
        document: the problem document as parsed (empty when the body was not JSON).
    """

    def __init__(
        self,
        status: int,
        detail: str,
        errors: Optional[List[FieldError]] = None,
        *,
        title: str = "",
        method: str = "",
        url: str = "",
        document: Optional[Mapping[str, Any]] = None,
    ) -> None:
        self.status = status
        self.title = title
        self.detail = detail
        self.errors: List[FieldError] = list(errors or [])
        self.method = method
        self.url = url
        self.document: Dict[str, Any] = dict(document or {})
        super().__init__(self._text())

    @property
    def paths(self) -> List[str]:
        """The JSON Pointer (or field name) of each error, in the server's order."""
        return [e.path for e in self.errors]

    def _text(self) -> str:
        head = f"{self.status}"
        if self.title:
            head += f" {self.title}"
        if self.method or self.url:
            head += f" ({self.method} {self.url})".replace("( ", "(")
        lines = [f"{head}: {self.detail}"]
        lines += [f"  {e}" for e in self.errors]
        return "\n".join(lines)

    @classmethod
    def from_response(
        cls, status: int, reason: str, content_type: str, body: bytes, method: str, url: str
    ) -> "ProblemError":
        """Build the error from a response; a body that is not a problem document becomes the
        detail as text, so that nothing the server said is lost."""
        import json

        text = body.decode("utf-8", errors="replace")
        document: Dict[str, Any] = {}
        if "json" in content_type:
            try:
                parsed = json.loads(text)
                if isinstance(parsed, dict):
                    document = parsed
            except ValueError:
                pass
        errors = []
        for item in document.get("errors") or []:
            if isinstance(item, dict):
                member = item.get("member")
                errors.append(
                    FieldError(
                        path=str(item.get("path", "")),
                        message=str(item.get("message", "")),
                        member=member if isinstance(member, int) else None,
                    )
                )
        detail = str(document.get("detail") or text.strip() or reason)
        return cls(
            int(document.get("status") or status),
            detail,
            errors,
            title=str(document.get("title") or reason),
            method=method,
            url=url,
            document=document,
        )


class ServerUnavailable(PeridynError, ConnectionError):
    """The server could not be reached (refused, reset, or not answering in time)."""


class WaitTimeout(PeridynError, TimeoutError):
    """A :meth:`Job.wait` or :meth:`Study.wait` ran out of time before the run finished.

    ``last`` holds the job or study as last seen, so the caller can report its progress.
    """

    def __init__(self, message: str, last: Any = None) -> None:
        super().__init__(message)
        self.last = last


class JobDeleted(PeridynError):
    """The job was deleted while it was being followed."""
