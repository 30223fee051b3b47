"""The output folder of a campaign: what is in it and how it is (re)opened.

Files in DIR:

- ``campaign.json``: the spec as run (:meth:`CampaignSpec.describe`, with its
  fingerprint); written first; ``--resume`` refuses a folder of another campaign.
- ``results.csv``: one row per flight, appended and flushed as flights finish
  (:mod:`drake_codesign.campaign.results`).
- ``certificates/<name>.json`` (+ ``<name>.settings.json``): synthesized
  certificates, the cache by settings a resumed campaign reads instead of
  synthesizing again.
- ``summary.json`` and the figures: written when every flight is done.

A folder with a results.csv is never overwritten: without ``--resume`` the
campaign stops with an error before touching it.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path

from drake_codesign.campaign.results import FlightRow, ResultsWriter, read_results
from drake_codesign.campaign.spec import CampaignSpec
from drake_codesign.control.certificate import Certificate, write_json_atomically
from drake_codesign.errors import InputError
from drake_codesign.outputs import check_not_a_file

log = logging.getLogger(__name__)

MANIFEST = "campaign.json"
RESULTS = "results.csv"
SUMMARY = "summary.json"
CERTIFICATES = "certificates"
FIGURES = ("error_bounds.png", "chain_hold_rate.png", "codesign.png")
"""The figures' file names (:mod:`drake_codesign.campaign.figures`; codesign: sweeps only)."""
WRITTEN = (MANIFEST, SUMMARY, CERTIFICATES, *FIGURES)
"""What a new campaign writes besides results.csv; a folder holding one is refused
without ``--resume`` (its files would be replaced; other files are left alone)."""


@dataclass
class CampaignFolder:
    """An opened output folder.

    Attributes:
        path: the folder.  rows: rows already in results.csv (resumed), in file order.
        keep_bytes: length of results.csv's complete lines.
    """

    path: Path
    rows: list[FlightRow]
    keep_bytes: int = 0

    @staticmethod
    def open(path: str | Path, spec: CampaignSpec, resume: bool) -> CampaignFolder:
        """Creates (or, with ``resume``, reopens) the folder for ``spec``.

        Raises:
            InputError: the folder cannot be written, holds results without ``resume``,
                or (``resume``) holds another campaign or none.
        """
        path = Path(path)
        manifest, results = path / MANIFEST, path / RESULTS
        check_not_a_file(path)
        if resume:
            return CampaignFolder._reopen(path, spec)
        if results.exists():
            raise InputError(
                str(results), "", "exists: continue that campaign with --resume, or choose "
                "another --out",
            )  # fmt: skip
        for name in WRITTEN:  # a file the campaign would replace without --resume
            if (path / name).exists():
                raise InputError(
                    str(path / name), "", "exists and a new campaign would replace it: "
                    "continue that campaign with --resume, or choose another --out",
                )  # fmt: skip
        try:
            path.mkdir(parents=True, exist_ok=True)
            write_json_atomically(manifest, spec.describe())
        except OSError as error:
            raise InputError(str(path), "", f"cannot write: {error.strerror}") from None
        return CampaignFolder(path, [], 0)

    @staticmethod
    def _reopen(path: Path, spec: CampaignSpec) -> CampaignFolder:
        manifest = path / MANIFEST
        if not manifest.is_file():
            raise InputError(str(path), "", f"nothing to resume: no {MANIFEST} in this folder")
        try:
            stored = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise InputError(str(manifest), "", f"cannot read: {error}") from None
        if not isinstance(stored, dict) or stored.get("fingerprint") != spec.fingerprint():
            raise InputError(
                str(manifest), "fingerprint", "written by another campaign (missions, "
                "controller, winds, seeds, sweep or model differ): resume with the same "
                "campaign file, or choose another --out",
            )  # fmt: skip
        results = path / RESULTS
        if not results.exists():
            return CampaignFolder(path, [], 0)
        rows, keep = read_results(results)
        return CampaignFolder(path, rows, keep)

    def writer(self) -> ResultsWriter:
        """The results.csv appender (a cut-off last line is dropped first)."""
        return ResultsWriter(self.path / RESULTS, self.keep_bytes)

    def certificate_path(self, name: str) -> Path:
        return self.path / CERTIFICATES / f"{name}.json"

    def cached_certificate(self, name: str) -> Certificate | None:
        """A synthesized certificate saved by an earlier session, or None."""
        path = self.certificate_path(name)
        if not path.is_file():
            return None
        try:
            return Certificate.load(path)
        except InputError as error:
            log.warning("synthesizing again: the cached certificate is unusable (%s)", error)
            return None

    def save_certificate(self, name: str, certificate: Certificate, settings) -> None:
        """Saves a synthesized certificate and its settings (both atomically)."""
        path = self.certificate_path(name)
        certificate.save(path)
        write_json_atomically(path.with_name(f"{name}.settings.json"), dataclasses.asdict(settings))

    def write_summary(self, summary: dict) -> Path:
        path = self.path / SUMMARY
        write_json_atomically(path, summary)
        return path
