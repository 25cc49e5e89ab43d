"""Errors of the HTTP service: each carries its status, a short code and a one-line detail.

Every error response has the body ``{"error": CODE, "detail": MESSAGE}``.
"""

from __future__ import annotations


class RequestError(Exception):
    """A request the service refuses, with the HTTP status to answer it with.

    Parameters
    ----------
    status
        HTTP status code.
    error
        Short machine-readable code (e.g. ``"invalid_input"``).
    detail
        One line for a person, naming what is wrong.
    headers
        Extra response headers (e.g. ``Retry-After``).
    """

    def __init__(
        self, status: int, error: str, detail: str, headers: dict[str, str] | None = None
    ) -> None:
        super().__init__(detail)
        self.status = status
        self.error = error
        self.detail = detail
        self.headers = headers or {}

    def body(self) -> dict[str, str]:
        """The JSON body of the error response."""
        return {"error": self.error, "detail": self.detail}


def bad_request(detail: str) -> RequestError:
    """400: the body is not a JSON document of the expected shape."""
    return RequestError(400, "bad_request", detail)


def unauthorized(detail: str) -> RequestError:
    """401: missing or wrong bearer token."""
    return RequestError(401, "unauthorized", detail, {"WWW-Authenticate": "Bearer"})


def not_found(detail: str) -> RequestError:
    """404: unknown job, fleet, map or path."""
    return RequestError(404, "not_found", detail)


def conflict(detail: str) -> RequestError:
    """409: the request does not fit the resource's state (e.g. re-running a finished job)."""
    return RequestError(409, "conflict", detail)


def too_large(detail: str) -> RequestError:
    """413: the body or the instance is larger than this server accepts."""
    return RequestError(413, "too_large", detail)


def invalid(detail: str) -> RequestError:
    """422: well-formed JSON that describes an invalid instance or option."""
    return RequestError(422, "invalid_input", detail)


def queue_full(detail: str) -> RequestError:
    """503: every worker is busy and the queue is full; retry later."""
    return RequestError(503, "queue_full", detail, {"Retry-After": "1"})
