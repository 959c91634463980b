"""The native module: plain values in, JSON text or a path out (laservs/__init__.py wraps it)."""

from typing import Any, Callable, Dict, List, Optional

def toml_of_json(json: str) -> str: ...
def run(
    path: Optional[str],
    text: Optional[str],
    dir: str,
    edits: List[str],
    options: Dict[str, Any],
    progress: Optional[Callable[[str, int, int], None]] = None,
) -> str: ...
def read_summary(dir: str) -> str: ...
def simulate(path: Optional[str], text: Optional[str], dir: str, seed: int, backend: str) -> str: ...
def replay(
    config: str,
    point: int,
    trial: int,
    controller: str,
    seed: Optional[int] = None,
    backend: Optional[str] = None,
) -> str: ...
def keys() -> str: ...
