"""Request bodies before FastAPI parses them: size and depth limits, YAML, and parse errors that
name the line and column.

- A body over ``SPH_MAX_BODY_BYTES`` answers 413 after the rest of it is read and dropped (up to
  ``DRAIN_FACTOR`` times the limit): a server that answers and closes while the client still
  sends makes the client see a reset connection instead of the answer. A client that asked
  ``Expect: 100-continue`` with a too large ``Content-Length`` gets the 413 before it sends.
- ``application/yaml`` (or ``text/yaml``, ``application/x-yaml``) is parsed safely, without
  aliases (no "billion laughs"), and handed on as JSON.
- JSON and YAML that do not parse answer 422 with the parser's message, line and column.
- JSON (or YAML) nested deeper than ``MAX_DEPTH`` answers 400.
"""

from __future__ import annotations

import json
import re

import yaml
from fastapi.responses import JSONResponse

MAX_DEPTH = 64
DRAIN_FACTOR = 16
YAML_TYPES = ("application/yaml", "application/x-yaml", "text/yaml", "text/x-yaml")
_STRINGS = re.compile(rb'"(?:\\.|[^"\\])*"')
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")


def json_depth(body: bytes) -> int:
    depth = best = 0
    for c in _STRINGS.sub(b"", body).translate(None, _NOT_BRACKETS):
        depth += 1 if c in b"[{" else -1
        best = max(best, depth)
    return best


class _NoAliasLoader(yaml.SafeLoader):
    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases (*name) are not accepted",
                                              event.start_mark)
        return super().compose_node(parent, index)


class BodyError(Exception):
    def __init__(self, status: int, detail):
        self.status, self.detail = status, detail


def _field_error(message: str) -> BodyError:
    return BodyError(422, [{"field": "body", "message": message}])


def yaml_to_json(body: bytes) -> bytes:
    try:
        data = yaml.load(body, Loader=_NoAliasLoader)   # noqa: S506 (a safe loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise _field_error(f"is not valid YAML: {exc.problem or exc.context}{where}") from None
    except yaml.YAMLError as exc:
        raise _field_error(f"is not valid YAML: {exc}") from None
    except RecursionError:
        raise BodyError(400, f"YAML nested deeper than {MAX_DEPTH} levels") from None
    # Dates and other YAML-only types become strings, which the schema then names as wrong.
    return json.dumps(data, default=str).encode()


def check_json(body: bytes) -> None:
    try:
        json.loads(body)
    except json.JSONDecodeError as exc:
        raise _field_error(f"is not valid JSON: {exc.msg} at line {exc.lineno}, "
                           f"column {exc.colno}") from None
    except (UnicodeDecodeError, RecursionError) as exc:
        raise _field_error(f"is not valid JSON ({type(exc).__name__})") from None


def _header(scope, name: bytes) -> str:
    for k, v in scope["headers"]:
        if k == name:
            return v.decode("latin-1")
    return ""


class BodyGuard:
    """ASGI middleware applying the rules above to POST, PUT and PATCH requests."""

    def __init__(self, app, max_bytes: int):
        self.app, self.max_bytes = app, max_bytes

    async def _too_large(self, scope, receive, send, size: int, more: bool):
        while more and size <= DRAIN_FACTOR * self.max_bytes:
            msg = await receive()
            size += len(msg.get("body", b""))
            more = msg["type"] != "http.disconnect" and msg.get("more_body", False)
        response = JSONResponse({"detail": f"request body larger than {self.max_bytes} bytes "
                                           "(SPH_MAX_BODY_BYTES)"}, 413,
                                headers={"Connection": "close"})
        await response(scope, receive, send)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "DELETE", "OPTIONS"):
            return await self.app(scope, receive, send)
        length = _header(scope, b"content-length")
        if length.isdigit() and int(length) > self.max_bytes and \
                _header(scope, b"expect").lower() == "100-continue":
            return await self._too_large(scope, receive, send, 0, False)
        chunks, size = [], 0
        while True:
            msg = await receive()
            if msg["type"] == "http.disconnect":
                return
            chunks.append(msg.get("body", b""))
            size += len(chunks[-1])
            if size > self.max_bytes:
                return await self._too_large(scope, receive, send, size,
                                             msg.get("more_body", False))
            if not msg.get("more_body"):
                break
        body = b"".join(chunks)
        ctype = _header(scope, b"content-type").split(";")[0].strip().lower()
        try:
            if ctype in YAML_TYPES:
                body = yaml_to_json(body)
                scope = {**scope, "headers": [(k, v) for k, v in scope["headers"]
                                              if k not in (b"content-type", b"content-length")]
                         + [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]}
            if json_depth(body) > MAX_DEPTH:
                raise BodyError(400, f"JSON nested deeper than {MAX_DEPTH} levels")
            if body and (ctype == "application/json" or ctype.endswith("+json") or
                         ctype in YAML_TYPES):
                check_json(body)
        except BodyError as exc:
            return await JSONResponse({"detail": exc.detail}, exc.status)(scope, receive, send)
        sent = False

        async def replay():
            nonlocal sent
            if sent:
                return await receive()
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}

        return await self.app(scope, replay, send)
