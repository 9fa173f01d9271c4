"""Finished units of a campaign (one trial, one labelled scene) kept on disk, so a killed run resumes.

Each unit's result is one JSON file, ``FOLDER/<kind>_<k:06d>.json``, written atomically the moment the
unit is done and stamped with the digest of the settings that made it. A rerun with the same settings
loads it instead of running the unit again; every unit is seeded by its index alone, so the resumed run
ends with the outputs of an uninterrupted one (timings aside). A record of other settings, or a damaged
one, is run again and overwritten, as the run's outputs replace the old run's.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from transgrasp import __version__
from transgrasp.core.io import atomic_save_json, remove_temporaries

__all__ = ["RECORDS_DIR", "RecordStore", "settings_digest"]

RECORDS_DIR = "records"
"""Where a command keeps its records, inside its ``--out`` folder."""


def settings_digest(settings: Mapping[str, Any]) -> str:
    """Short hash of JSON-ready settings (key order does not matter)."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()[:16]


class RecordStore:
    """Records of units ``k`` made with ``settings`` in ``folder`` (created at the first save).

    Args:
        folder: e.g. ``OUT/records``.
        kind: file-name stem of this kind of unit (``trial``, ``labels``).
        settings: everything a unit's result depends on (JSON-ready); a record made with other
            settings, or by another version of the package, does not count.
    """

    def __init__(self, folder: str | Path, kind: str, settings: Mapping[str, Any]):
        self.folder = Path(folder)
        self.kind = kind
        self.digest = settings_digest({**settings, "transgrasp_version": __version__})

    def path(self, k: int) -> Path:
        return self.folder / f"{self.kind}_{int(k):06d}.json"

    def load(self, k: int) -> dict[str, Any] | None:
        """Unit ``k``'s payload when a record of these settings is there, else None (run it).

        Also removes what a killed save of unit ``k`` left (its hidden staging file).
        """
        path = self.path(k)
        remove_temporaries(self.folder, f"{path.name}.")
        if not path.is_file():
            return None
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(record, dict) or record.get("settings_digest") != self.digest:
            return None
        payload = record.get("payload")
        return payload if isinstance(payload, dict) else None

    def save(self, k: int, payload: Mapping[str, Any]) -> None:
        """Write unit ``k``'s payload (JSON-ready; numpy values allowed) atomically."""
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_save_json(
            self.path(k), {"kind": self.kind, "index": int(k), "settings_digest": self.digest, "payload": dict(payload)}
        )
