"""Case documents: from a dict, a JSON file, or the name of one of the repository's cases
(``proto/cases``: ``smoke``, ``scb-mode1``, ``tear-x-dy0``, ...), which the package ships.

``PERIDYN_CASES_DIR`` names another folder of ``<name>.json`` files to take names from first.
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Union

CaseLike = Union[Mapping[str, Any], str, "os.PathLike[str]"]

_PACKAGED = Path(__file__).resolve().parent / "proto_cases"


def _folders() -> List[Path]:
    folders = []
    if os.environ.get("PERIDYN_CASES_DIR"):
        folders.append(Path(os.environ["PERIDYN_CASES_DIR"]))
    folders.append(_PACKAGED)
    return folders


def names() -> List[str]:
    """The case names :func:`load` knows, sorted."""
    found = set()
    for folder in _folders():
        if folder.is_dir():
            found.update(p.stem for p in folder.glob("*.json"))
    return sorted(found)


def load(name: str) -> Dict[str, Any]:
    """The case document of a named case (a fresh copy each call, free to change)."""
    for folder in _folders():
        path = folder / f"{name}.json"
        if path.is_file():
            return read_file(path)
    raise ValueError(f"no case named {name!r}; the known cases are {', '.join(names())}")


def read_file(path: Union[str, "os.PathLike[str]"]) -> Dict[str, Any]:
    """A case document from a JSON file; a file that is not a JSON object raises with the file,
    line and column named."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"no case file {p}") from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{p}: not JSON at line {e.lineno} column {e.colno}: {e.msg}") from None
    if not isinstance(document, dict):
        kind = type(document).__name__
        raise ValueError(f"{p}: a case is a JSON object, this file holds a {kind}")
    return document


def resolve(case: CaseLike) -> Dict[str, Any]:
    """The case document ``case`` stands for: a mapping as is (copied), an existing file read,
    otherwise a case name."""
    if isinstance(case, Mapping):
        return copy.deepcopy(dict(case))
    if isinstance(case, (str, os.PathLike)):
        path = Path(case)
        if path.is_file():
            return read_file(path)
        text = os.fspath(case)
        looks_like_path = isinstance(case, os.PathLike) or text.endswith(".json") or os.sep in text
        if looks_like_path:
            raise FileNotFoundError(f"no case file {path}")
        return load(text)
    raise TypeError(
        f"a case is a dict, a JSON file's path or a case name, got {type(case).__name__}"
    )
