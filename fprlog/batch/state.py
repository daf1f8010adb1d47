"""Resumability: one record per (log content, calibration options), written atomically.

Layout of a batch's output folder::

    OUT/records/<sha256>-<options hash>.json   the job's record (written last)
    OUT/reports/<stem>-<sha8>.calibration.json the fprlog.calibration/1 report
    OUT/reports/<stem>-<sha8>.html             the HTML report (--html)
    OUT/hashes.json                            sha256 cache by (path, size, mtime)

Every file is written to a temporary file in its folder and moved into place
with ``os.replace``; the record is written after the report files, so a record
on disk always names complete outputs. A crash or an interrupt therefore loses
only the logs in flight: their record is not there, and the next run does them.

A log is *done* when its record exists and is a final verdict: ``ok`` (with its
report, and its HTML when asked for), or ``failed`` / ``skipped`` for a reason
in the log itself (:class:`~fprlog.errors.FprlogError`). Internal errors and lost
workers are retried by the next run.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any, Mapping

from fprlog.atomic import atomic_target, atomic_write_bytes

__all__ = ["BatchState", "RECORD_SCHEMA", "atomic_target", "atomic_write", "file_sha256"]

_logger = logging.getLogger(__name__)

RECORD_SCHEMA = "fprlog.batch-record/1"


def atomic_write(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write text (UTF-8) or bytes to ``path`` atomically."""
    return atomic_write_bytes(path, data.encode("utf-8") if isinstance(data, str) else data)


def file_sha256(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's content.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


class BatchState:
    """The records and outputs of a batch in folder ``out`` (created if needed).

    Parameters
    ----------
    out : path
        The batch output folder; its parent must exist.
    """

    def __init__(self, out: str | os.PathLike) -> None:
        self.out = Path(out)
        self.records = self.out / "records"
        self.reports = self.out / "reports"
        for d in (self.out, self.records, self.reports):
            d.mkdir(exist_ok=True)
        self._hash_file = self.out / "hashes.json"
        self._hashes = self._load_hashes()

    # ------------------------------------------------------------ hashes
    def _load_hashes(self) -> dict[str, list]:
        try:
            data = json.loads(self._hash_file.read_text(encoding="utf-8"))
            return data if isinstance(data, dict) else {}
        except (OSError, ValueError):
            return {}

    def sha256(self, path: str | os.PathLike) -> str:
        """The file's SHA-256, from the cache when its size and mtime are unchanged.

        Raises
        ------
        OSError
            The file cannot be read.
        """
        p = os.path.abspath(path)
        st = os.stat(p)
        hit = self._hashes.get(p)
        if hit and hit[0] == st.st_size and hit[1] == st.st_mtime_ns:
            return hit[2]
        digest = file_sha256(p)
        self._hashes[p] = [st.st_size, st.st_mtime_ns, digest]
        return digest

    def save_hashes(self) -> None:
        """Write the hash cache (atomically)."""
        atomic_write(self._hash_file, json.dumps(self._hashes, sort_keys=True))

    # ------------------------------------------------------------ records
    def record_path(self, key: str) -> Path:
        return self.records / f"{key}.json"

    def load(self, key: str) -> dict[str, Any] | None:
        """The record of ``key``, or None (absent or unreadable: the log is redone)."""
        try:
            rec = json.loads(self.record_path(key).read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            _logger.warning("record %s unreadable (%s): the log will be redone", key, exc)
            return None
        return rec if isinstance(rec, dict) and rec.get("schema") == RECORD_SCHEMA else None

    def is_done(self, record: Mapping[str, Any] | None, *, html: bool = False) -> bool:
        """Whether ``record`` is a final result (see the module docstring)."""
        if not record:
            return False
        if record.get("status") == "ok":
            files = [record.get("report_file")] + ([record.get("html_file")] if html else [])
            return all(f and (self.out / f).is_file() for f in files)
        return bool((record.get("error") or {}).get("final"))

    def load_report(self, record: Mapping[str, Any]) -> dict[str, Any] | None:
        """The calibration report a record names, or None."""
        name = record.get("report_file")
        if not name:
            return None
        try:
            return json.loads((self.out / name).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def commit(self, result: Mapping[str, Any]) -> dict[str, Any]:
        """Store a job's result: report, HTML, then the record. Returns the record.

        The record keeps everything of the result but the report and HTML
        bodies, which it names instead (paths relative to the output folder).
        """
        from fprlog.report.json_report import write_report

        rec = {k: v for k, v in result.items() if k not in ("report", "html")}
        rec["schema"] = RECORD_SCHEMA
        stem = f"{Path(result['path']).stem}-{result['sha256'][:8]}"
        rec["report_file"] = rec["html_file"] = None
        if result.get("report") is not None:
            target = self.reports / f"{stem}.calibration.json"
            write_report(result["report"], target)
            rec["report_file"] = str(target.relative_to(self.out))
        if result.get("html") is not None:
            target = self.reports / f"{stem}.html"
            atomic_write(target, result["html"])
            rec["html_file"] = str(target.relative_to(self.out))
        atomic_write(self.record_path(result["key"]), json.dumps(rec, indent=1, sort_keys=True))
        return rec
