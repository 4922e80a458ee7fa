"""One run's result, below both masters: `Result` (a run's summary and trace, from `evsim range
--out`'s files or from the FMPy harness) and the trace.csv reader. api (the native runner) and
harness (the FMPy master) both build on it; it imports neither."""

from __future__ import annotations

import json
from pathlib import Path

from .errors import EvsimError


def split_header(cell: str) -> tuple:
    """`NAME [UNIT]` (a trace.csv header cell) -> (NAME, UNIT); a plain `NAME` -> (NAME, None)."""
    cell = cell.strip()
    name, sep, unit = cell.rpartition(" [")
    if sep and unit.endswith("]"):
        return name.strip(), unit[:-1]
    return cell, None


def read_trace(path, units=None):
    """A trace.csv as a DataFrame with plain column names; the units (from the header's
    `NAME [UNIT]` cells, else from `units`, a dict) in `.attrs["units"]`."""
    import pandas as pd

    frame = pd.read_csv(path)
    return with_units(frame, units)


def with_units(frame, units=None):
    """`frame` with its `NAME [UNIT]` columns renamed NAME and the units in
    `.attrs["units"]` (a plain column's from `units`, else "")."""
    names, found = [], {}
    for cell in frame.columns:
        name, unit = split_header(str(cell))
        names.append(name)
        found[name] = unit if unit is not None else (units or {}).get(name, "")
    frame.columns = names
    frame.attrs["units"] = found
    return frame


class Result:
    """One run: `summary` (the keys of summary.json), `trace` (a DataFrame, one row per
    trace sample), `units` (trace column -> unit), `master`, `name`, `out` (the run's
    directory, for a native run kept with out=..., or after save())."""

    def __init__(self, summary: dict, trace, master: str, name: str | None = None, out=None):
        self.summary = summary
        self.trace = trace
        self.master = master
        self.name = name or f"{summary.get('procedure', 'run')}-{master}"
        self.out = Path(out) if out is not None else None

    @property
    def units(self) -> dict:
        return dict(self.trace.attrs.get("units", {})) if self.trace is not None else {}

    def __repr__(self):
        s = self.summary
        return (f"<evsim.Result {self.name}: {s.get('stop_reason')} after {s.get('range_km', 0):.2f} km, "
                f"{s.get('consumption_wh_per_km', 0):.1f} Wh/km ({self.master})>")

    @classmethod
    def from_dir(cls, path, master="native", name=None, units=None) -> "Result":
        """A run directory written by `evsim range --out` (summary.json, trace.csv)."""
        path = Path(path)
        try:
            summary = json.loads((path / "summary.json").read_text())
        except (OSError, ValueError) as e:
            raise EvsimError(f"{path}: summary.json: {e}") from None
        trace = read_trace(path / "trace.csv", units) if (path / "trace.csv").is_file() else None
        return cls(summary, trace, master, name or path.name, path)

    @classmethod
    def from_harness(cls, summary: dict, name=None) -> "Result":
        """What evsim.harness.run(..., trace=True) returns."""
        import pandas as pd

        summary = dict(summary)
        columns = summary.pop("trace", None)
        units = summary.pop("trace_units", {})
        trace = None
        if columns is not None:
            trace = pd.DataFrame(columns)
            trace.attrs["units"] = dict(units)
        return cls(summary, trace, "fmpy", name)

    def save(self, out) -> Path:
        """Writes OUT/summary.json and OUT/trace.csv (header `NAME [UNIT]`), as `evsim range
        --out` does; returns OUT."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2) + "\n")
        if self.trace is not None:
            units = self.units
            frame = self.trace.copy()
            frame.columns = [f"{c} [{units[c]}]" if units.get(c) else str(c) for c in frame.columns]
            frame.to_csv(out / "trace.csv", index=False, float_format=lambda x: repr(float(x)), lineterminator="\n")
        self.out = out
        return out
