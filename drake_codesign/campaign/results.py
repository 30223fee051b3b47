"""results.csv: one row per flight, appended as flights finish, read back for ``--resume``.

:class:`FlightRow` is one row; :data:`COLUMNS` its header. Numbers are written
with Python's shortest round-trip form (``repr``), so a row read back compares
equal to the row written; a missing number (a flight that failed before it was
measured) is an empty field, read back as NaN. :class:`ResultsWriter` appends
and flushes every row to disk as it arrives, so a killed campaign keeps every
finished flight; :func:`read_results` reads a file back, dropping a last line
that was cut off mid-write. :class:`ResultsTable` is what
:func:`drake_codesign.campaign.run` returns.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from drake_codesign.errors import InputError

NAN = float("nan")


@dataclass(frozen=True)
class FlightRow:
    """One flight of a campaign and what it measured (errors: max over the fleet's UAVs,
    inf-norm; NaN where the flight failed before measuring it).

    Attributes:
        mission: the mission's name.
        velocity, acceleration, jerk: the limits flown (the sweep point's or the
            mission's), m/s, m/s^2, m/s^3.
        certificate: the certificate's name (shipped name, path, or synthesized file).
        wind: per-axis wind bound, m/s^2.  seed: the wind's seed.
        planned_robustness: exact robustness of the plan at its samples, m.
        planned_robustness_continuous: certified lower bound between samples, m.
        required_margin: the margin the certificate needs, m.
        certified_slack: planned_robustness_continuous - required_margin, m (>= 0: the plan
            certifies the margin).
        simulated_robustness: robustness of the flown trace at the control period, m.
        position_error: max |p - p_ref| over the dense log, m.
        position_error_continuous: its bound over continuous time (what the chain checks), m.
        delta_position: the certificate's position bound, m.
        velocity_error (m/s), delta_velocity; attitude_error, delta_attitude (rad, or a ratio
            for flat certificates): the other error groups and their bounds.
        mixer_clamps, saturation_events: summed over the UAVs (-1: not measured).
        chain_holds: every checked link of the guarantee chain held (a link that is not
            checked, e.g. ``rotors`` for an 8-state certificate, is not counted; False for
            a failed flight).
        failed_links: the links that failed, ``;``-separated (wind, margin, tracking,
            inputs, rotors, spec: :attr:`drake_codesign.pipeline.CodesignResult.chain_links`;
            rotors only for a rotor-level certificate).
        error: why the task failed, one line; empty when it did not.
        wall_s: wall time of the flight task (simulation and checks), s.
    """

    mission: str
    velocity: float
    acceleration: float
    jerk: float
    certificate: str
    wind: float
    seed: int
    planned_robustness: float = NAN
    planned_robustness_continuous: float = NAN
    required_margin: float = NAN
    certified_slack: float = NAN
    simulated_robustness: float = NAN
    position_error: float = NAN
    position_error_continuous: float = NAN
    delta_position: float = NAN
    velocity_error: float = NAN
    delta_velocity: float = NAN
    attitude_error: float = NAN
    delta_attitude: float = NAN
    mixer_clamps: int = -1
    saturation_events: int = -1
    chain_holds: bool = False
    failed_links: str = ""
    error: str = ""
    wall_s: float = NAN

    @property
    def key(self) -> tuple[str, float, float, float, float, int]:
        """What identifies the flight in a campaign: (mission, v, a, j, wind, seed)."""
        return (self.mission, self.velocity, self.acceleration, self.jerk, self.wind, self.seed)

    @property
    def failed(self) -> bool:
        """The task raised (the row carries its error)."""
        return bool(self.error)


COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(FlightRow))
_TYPES = {f.name: f.type for f in fields(FlightRow)}


def one_line(text: str, limit: int = 500) -> str:
    """``text`` on one line (whitespace runs to one space), at most ``limit`` characters."""
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _format(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def _parse(name: str, text: str) -> Any:
    kind = _TYPES[name]
    if kind == "bool":
        if text not in ("true", "false"):
            raise ValueError(f"expected true or false, got '{text}'")
        return text == "true"
    if kind == "int":
        return int(text)
    if kind == "float":
        return NAN if text == "" else float(text)
    return text


def format_row(row: FlightRow) -> str:
    """One CSV line (with its newline) for ``row``."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(_format(v) for v in astuple(row))
    return buffer.getvalue()


def header_line() -> str:
    """The CSV header line, with its newline."""
    return ",".join(COLUMNS) + "\n"


def read_results(path: Path) -> tuple[list[FlightRow], int]:
    """The rows of a results.csv and the byte length of its complete lines.

    A last line without its newline (the campaign was killed while writing it) is not
    a row: the caller truncates the file to the returned length before appending.

    Raises:
        InputError: another header, or a complete row that does not parse (naming its line).
    """
    source = str(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise InputError(source, "", f"cannot read: {error.strerror}") from None
    complete = data[: data.rfind(b"\n") + 1]
    try:
        text = complete.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InputError(source, f"byte {error.start}", "not UTF-8 text") from None
    lines = text.splitlines(keepends=True)
    if not lines:
        return [], 0
    if lines[0] != header_line():
        raise InputError(source, "line 1", "not a campaign results.csv (another header)")
    rows = []
    for number, fields_ in enumerate(csv.reader(lines[1:]), start=2):
        if len(fields_) != len(COLUMNS):
            raise InputError(
                source, f"line {number}", f"expected {len(COLUMNS)} fields, got {len(fields_)}"
            )
        try:
            values = {name: _parse(name, text) for name, text in zip(COLUMNS, fields_, strict=True)}
        except ValueError as error:
            raise InputError(source, f"line {number}", f"bad value: {error}") from None
        rows.append(FlightRow(**values))
    return rows, len(complete)


class ResultsWriter:
    """Appends rows to a results.csv, each flushed to disk before :meth:`write` returns.

    Args:
        path: the file; created with its header when missing or empty.
        keep_bytes: for a resumed file, the length of its complete lines
            (:func:`read_results`); anything after it (a cut-off line) is removed.
    """

    def __init__(self, path: Path, keep_bytes: int = 0):
        self.path = Path(path)
        try:
            self._file = open(self.path, "r+" if self.path.exists() else "w", encoding="utf-8")  # noqa: SIM115
            self._file.truncate(keep_bytes)
            self._file.seek(keep_bytes)
            if keep_bytes == 0:
                self._file.write(header_line())
                self._sync()
        except OSError as error:
            raise InputError(str(self.path), "", f"cannot write: {error.strerror}") from None

    def write(self, row: FlightRow) -> None:
        """Appends one row and flushes it to disk."""
        self._file.write(format_row(row))
        self._sync()

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class ResultsTable:
    """The rows of a campaign, in the campaign's order (mission, sweep point, wind, seed).

    ``table.column("position_error")`` gives a numpy array of one column;
    ``table.where(mission="reach-avoid", wind=0.3)`` the rows matching every given
    column; ``table.to_pandas()`` a DataFrame when pandas is installed.
    """

    rows: tuple[FlightRow, ...]

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[FlightRow]:
        return iter(self.rows)

    def __getitem__(self, index: int) -> FlightRow:
        return self.rows[index]

    @property
    def columns(self) -> tuple[str, ...]:
        return COLUMNS

    def column(self, name: str) -> np.ndarray:
        """One column as an array (float for numbers, bool, or object for text)."""
        if name not in _TYPES:
            raise KeyError(f"no column {name!r} (columns: {', '.join(COLUMNS)})")
        values = [getattr(row, name) for row in self.rows]
        kind = {"float": float, "int": int, "bool": bool}.get(_TYPES[name], object)
        return np.array(values, dtype=kind)

    def where(self, **equals: Any) -> ResultsTable:
        """The rows whose columns equal every given value."""
        for name in equals:
            if name not in _TYPES:
                raise KeyError(f"no column {name!r}")
        return ResultsTable(
            tuple(r for r in self.rows if all(getattr(r, k) == v for k, v in equals.items()))
        )

    def to_pandas(self):
        """The table as a pandas DataFrame (pandas is not a dependency: install it)."""
        import pandas

        return pandas.DataFrame([astuple(r) for r in self.rows], columns=list(COLUMNS))

    def to_csv(self) -> str:
        """The table as results.csv text."""
        return header_line() + "".join(format_row(r) for r in self.rows)


def ordered(rows: Iterable[FlightRow], keys: Iterable[tuple]) -> ResultsTable:
    """The rows in the order of ``keys`` (rows whose key is not listed come last)."""
    position = {key: i for i, key in enumerate(keys)}
    return ResultsTable(tuple(sorted(rows, key=lambda r: position.get(r.key, len(position)))))
