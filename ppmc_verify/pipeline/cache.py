"""The results cache: stage results as JSON files under the user's cache directory, never trusted.

An entry is one JSON file named by the SHA-256 of its key -- the gain set's SHA-256, the stage, the
options the stage ran with, and the tool's version (the package version and a hash of the package's
source, so that a changed algorithm never reads an old result).  The file repeats the key and carries
the SHA-256 of its payload; :meth:`ResultsCache.load` returns the payload only when every key field
is equal and the hash matches, else None (a damaged, foreign or stale entry is ignored, and the stage
recomputes and overwrites it).  Only JSON is stored, never pickle.  The payload hash catches damage,
not a deliberate edit: what a verdict rests on is re-proved by its stage's decoder before use
(certificates by the exact checker), and what is information only says so.

The directory is ``PPMC_VERIFY_CACHE_DIR`` when set (the test suite points it to a temporary
directory), else ``platformdirs.user_cache_dir("ppmc-verify")``; ``ppmc-verify cache clear`` empties it.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

CACHE_ENV = "PPMC_VERIFY_CACHE_DIR"
FORMAT = "ppmc-verify-cache/1"
MAX_ENTRY_BYTES = 64 * 2**20
"""A larger file is not read (a cache entry of this tool is far smaller)."""
_SUFFIX = ".ppmc-cache.json"


def cache_dir() -> Path:
    """``PPMC_VERIFY_CACHE_DIR`` if set, else the user's cache directory for ppmc-verify (platformdirs)."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("ppmc-verify", appauthor=False))


def _source_hash() -> str:
    """SHA-256 (16 hex digits) of the package's Python sources: any code change is a new tool version."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


_VERSION: str | None = None


def tool_version() -> str:
    """The package version and the source hash, e.g. ``0.1.0+3f2a...``."""
    global _VERSION
    if _VERSION is None:
        from ppmc_verify import __version__

        _VERSION = f"{__version__}+{_source_hash()}"
    return _VERSION


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


class ResultsCache:
    """Load and store stage payloads (JSON values) in ``directory`` (default :func:`cache_dir`).

    ``enabled=False`` (``--no-cache``): nothing is read or written.  Storing is best effort: a cache
    that cannot be written (read-only, full) never fails a run.
    """

    def __init__(self, directory: str | Path | None = None, *, enabled: bool = True) -> None:
        self.enabled = enabled
        self.directory = Path(directory) if directory is not None else cache_dir()
        self.hits: list[str] = []
        self.rejected: list[str] = []

    def _key(self, gainset_sha256: str, stage: str, options: Any) -> dict[str, Any]:
        return {"format": FORMAT, "tool_version": tool_version(), "gainset_sha256": gainset_sha256, "stage": stage,
                "options": json.loads(_canonical(options))}

    def path(self, gainset_sha256: str, stage: str, options: Any) -> Path:
        """The file of this entry (whether or not it exists)."""
        slug = "".join(c if c.isalnum() else "-" for c in stage)
        return self.directory / f"{slug}-{_sha(_canonical(self._key(gainset_sha256, stage, options)))[:40]}{_SUFFIX}"

    def load(self, gainset_sha256: str, stage: str, options: Any) -> Any | None:
        """The stored payload, or None: no entry, or one that is damaged, foreign (another key) or stale."""
        if not self.enabled:
            return None
        p = self.path(gainset_sha256, stage, options)
        try:
            if not p.is_file():
                return None
            if p.stat().st_size > MAX_ENTRY_BYTES:
                raise ValueError("too large")
            doc = json.loads(p.read_text(encoding="utf-8"))
            key = self._key(gainset_sha256, stage, options)
            if not isinstance(doc, dict) or any(doc.get(k) != v for k, v in key.items()):
                raise ValueError("foreign entry")
            if doc.get("payload_sha256") != _sha(_canonical(doc.get("payload"))):
                raise ValueError("payload hash")
        except (OSError, ValueError, TypeError, RecursionError):  # damaged or foreign: ignored, recomputed
            self.rejected.append(stage)
            return None
        self.hits.append(stage)
        return doc["payload"]

    def reject(self, stage: str) -> None:
        """A decoder refused a loaded payload (its re-check failed): counted as rejected, not as a hit."""
        if stage in self.hits:
            self.hits.remove(stage)
        self.rejected.append(stage)

    def store(self, gainset_sha256: str, stage: str, options: Any, payload: Any) -> Path | None:
        """Write the entry atomically (replacing an older one); None when nothing was written."""
        if not self.enabled:
            return None
        from ppmc_verify.fileio import atomic_write

        try:
            doc = self._key(gainset_sha256, stage, options)
            # the payload keeps its key order (a certificate's text is rebuilt byte for byte); the hash is of the
            # canonical (sorted) form, which also refuses what is not JSON
            doc["payload"] = payload
            doc["payload_sha256"] = _sha(_canonical(payload))
            self.directory.mkdir(parents=True, exist_ok=True)
            return atomic_write(self.path(gainset_sha256, stage, options), json.dumps(doc, allow_nan=False) + "\n",
                                force=True)
        except (OSError, ValueError, TypeError):  # best effort: the run's result does not depend on it
            return None


def clear(directory: str | Path | None = None) -> int:
    """Remove every cache entry of this tool in ``directory`` (default :func:`cache_dir`); the number removed."""
    d = Path(directory) if directory is not None else cache_dir()
    n = 0
    if d.is_dir():
        for p in d.glob(f"*{_SUFFIX}"):
            try:
                p.unlink()
                n += 1
            except OSError:
                pass
    return n


__all__ = ["CACHE_ENV", "FORMAT", "ResultsCache", "cache_dir", "clear", "tool_version"]
