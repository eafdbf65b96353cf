"""The manifest of a generated folder: what was generated, from what, by which tools."""

from __future__ import annotations

import hashlib
import json

MANIFEST = "manifest.json"
FORMAT = 1


def emit_manifest(name: str, meta: dict, files: dict[str, str], ops: dict[str, dict]) -> str:
    """JSON text: `meta` (from the caller), file hashes and operation counts, sorted keys."""
    body = {
        "format": FORMAT,
        "generator": "eomgen",
        "name": name,
        **meta,
        "files": {path: hashlib.sha256(text.encode()).hexdigest()
                  for path, text in sorted(files.items())},
        "operations": ops,
    }
    return json.dumps(body, indent=2, sort_keys=True) + "\n"


def read_manifest(text: str) -> dict:
    data = json.loads(text)
    if not isinstance(data, dict) or data.get("generator") != "eomgen":
        raise ValueError("not an eomgen manifest")
    return data
