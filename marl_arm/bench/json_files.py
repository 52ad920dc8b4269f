"""Reading the harness's JSON files (`result.json`, `meta.json`, a `runs.jsonl` line) so that a
damaged one is named in one line, with what to do about it, instead of a traceback."""
from __future__ import annotations

import json

EDITED = "a truncated or edited file; `marl-arm bench` rewrites it"


def json_object(text: str, where: str, remedy: str = EDITED) -> dict:
    """`text` parsed as one JSON object; ValueError naming `where` (a path, or a path and line)
    and `remedy` when it is not JSON or not an object."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{where} is not JSON ({error}): {remedy}") from error
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a JSON object, got {type(data).__name__}: {remedy}")
    return data
