"""A small client for haze-server, standard library only (Python 3.9+: plain Python, Blender's
bundled Python, Houdini's hython).

    from haze_client import Client
    haze = Client("http://127.0.0.1:8080", token=None)
    volume = haze.upload("smoke.vdb")            # skipped when the server has these bytes
    png = haze.render({"quality": "preview"}, volume["id"])
    haze.render_to_file({"camera": {...}}, "out.exr", volume="smoke.vdb")

Every failure the server reports raises HazeError with its status, code, message and field
(docs/API.md); a server that cannot be reached raises HazeError with status 0.
"""
from __future__ import annotations

import hashlib
import json
import os
import urllib.error
import urllib.request
from typing import Any, Dict, List, Optional, Union

__all__ = ["Client", "HazeError", "RenderResult", "volume_id"]

PathOrBytes = Union[str, "os.PathLike[str]", bytes]


class HazeError(Exception):
    """The server's JSON error, or status 0 when it could not be reached."""

    def __init__(self, status: int, code: str, message: str, field: Optional[str] = None):
        self.status, self.code, self.message, self.field = status, code, message, field
        where = f" ({field})" if field else ""
        super().__init__(f"{status} {code}: {message}{where}")


class RenderResult:
    """An image as the server sent it, with what the render did."""

    def __init__(self, image: bytes, content_type: str, headers: Dict[str, str]):
        self.image = image
        self.content_type = content_type  # image/png or image/x-exr
        self.afm_cache = headers.get("x-haze-afm-cache")  # "hit", "miss", or "none" (no map read)
        self.server_timing = headers.get("server-timing", "")
        self.volume = headers.get("x-haze-volume")


def volume_id(data: PathOrBytes) -> str:
    """The id the server gives these bytes: their sha256 in lower-case hex."""
    digest = hashlib.sha256()
    if isinstance(data, bytes):
        digest.update(data)
    else:
        with open(data, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def _is_id(text: str) -> bool:
    return len(text) == 64 and all(c in "0123456789abcdef" for c in text)


class Client:
    def __init__(self, url: str = "http://127.0.0.1:8080", token: Optional[str] = None, timeout: float = 300):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout

    # -- routes ---------------------------------------------------------------------------
    def health(self) -> Dict[str, Any]:
        return self._json("GET", "/healthz")

    def volumes(self) -> List[Dict[str, Any]]:
        return self._json("GET", "/v1/volumes")["volumes"]

    def volume(self, id: str) -> Optional[Dict[str, Any]]:
        """The stored volume's description, or None when the server does not have it."""
        try:
            return self._json("GET", f"/v1/volumes/{id}")
        except HazeError as e:
            if e.status == 404:
                return None
            raise

    def upload(self, data: PathOrBytes) -> Dict[str, Any]:
        """Stores a .vdb file (a path or its bytes) unless the server already has these bytes;
        returns the volume's description, with "uploaded" telling whether bytes were sent."""
        existing = self.volume(volume_id(data))
        if existing is not None:
            return dict(existing, uploaded=False)
        if not isinstance(data, bytes):
            with open(data, "rb") as f:
                data = f.read()
        described = self._json("POST", "/v1/volumes", data, "application/octet-stream")
        return dict(described, uploaded=True)

    def delete(self, id: str) -> bool:
        try:
            self._json("DELETE", f"/v1/volumes/{id}")
            return True
        except HazeError as e:
            if e.status == 404:
                return False
            raise

    def render(self, scene: Dict[str, Any], volume: Optional[PathOrBytes] = None) -> RenderResult:
        """Renders `scene` (../shared/SPEC.md §2). `volume` is a stored id, a local .vdb path or
        its bytes (uploaded when the server lacks them); without it the scene's own "volume"."""
        scene = dict(scene)
        source = volume if volume is not None else scene.get("volume")
        if source is None:
            raise HazeError(0, "invalid_scene", "no volume: pass one or set the scene's \"volume\"", "volume")
        id = source if isinstance(source, str) and _is_id(source) else self.upload(source)["id"]
        scene["volume"] = id
        body = json.dumps(scene).encode()
        status, headers, data = self._request("POST", f"/v1/volumes/{id}/render", body, "application/json")
        return RenderResult(data, headers.get("content-type", ""), headers)

    def render_to_file(self, scene: Dict[str, Any], path: Union[str, "os.PathLike[str]"],
                       volume: Optional[PathOrBytes] = None) -> RenderResult:
        """Renders to `path`; its extension (.png or .exr) sets output.format."""
        extension = os.path.splitext(os.fspath(path))[1].lower()
        if extension not in (".png", ".exr"):
            raise HazeError(0, "invalid_output", f"{os.fspath(path)}: the output must end in .png or .exr", "output")
        scene = dict(scene)
        scene["output"] = dict(scene.get("output") or {}, format=extension[1:])
        result = self.render(scene, volume)
        with open(path, "wb") as f:
            f.write(result.image)
        return result

    # -- transport ------------------------------------------------------------------------
    def _json(self, method: str, path: str, body: Optional[bytes] = None, content_type: Optional[str] = None) -> Any:
        _, _, data = self._request(method, path, body, content_type)
        return json.loads(data)

    def _request(self, method: str, path: str, body: Optional[bytes], content_type: Optional[str]):
        request = urllib.request.Request(self.url + path, data=body, method=method)
        if content_type:
            request.add_header("Content-Type", content_type)
        if self.token:
            request.add_header("Authorization", f"Bearer {self.token}")
        try:
            with urllib.request.urlopen(request, timeout=self.timeout) as response:
                headers = {k.lower(): v for k, v in response.headers.items()}
                return response.status, headers, response.read()
        except urllib.error.HTTPError as e:
            raw = e.read()
            try:
                error = json.loads(raw)["error"]
                raise HazeError(e.code, error.get("code", ""), error.get("message", ""), error.get("field")) from None
            except (ValueError, KeyError, TypeError):
                raise HazeError(e.code, "http_error", raw.decode(errors="replace")[:500]) from None
        except (urllib.error.URLError, OSError) as e:
            reason = getattr(e, "reason", e)
            raise HazeError(0, "unreachable", f"{self.url}: {reason}") from None
