"""The study definition, read from the SSP that carries it.

`evsim package` writes the study (trace columns, energy groups, stored terms, supply
variables, stop reasons, procedures, default step, summary fields) into Mamba.ssp as
``resources/evsim-study.json``; the Rust side defines it once (tools/evsim/src/study/definition.rs) and
every Python consumer reads it from the SSP, never from a copy of its own.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass

from .errors import EvsimError

ENTRY = "resources/evsim-study.json"
FORMAT = "evsim-study/1"


class StudyError(EvsimError):
    """The SSP carries no study definition, or one this package cannot read."""


@dataclass(frozen=True)
class Term:
    variable: str  # instance.variable
    sign: float
    required: bool  # False: read as 0 when the instance lacks the variable (a vendor FMU)


@dataclass(frozen=True)
class Group:
    key: str
    label: str
    kind: str  # "loss" or "other"
    in_balance: bool
    terms: tuple


@dataclass(frozen=True)
class Column:
    name: str
    unit: str
    variable: str | None  # None for time
    description: str


@dataclass(frozen=True)
class Balance:
    """Energies at the end of a run, in J: the groups by key, the supply, the residual."""

    groups: dict
    e_nom: float
    e_ocv: float
    residual: float


def _terms(items) -> tuple:
    return tuple(Term(t["variable"], float(t["sign"]), bool(t["required"])) for t in items)


@dataclass(frozen=True)
class Study:
    default_step_s: float
    trace_rate_hz: float
    procedures: dict  # name -> description
    stop_reasons: dict  # name -> description
    finished_variable: str
    supply_nominal: str
    supply_ocv: str
    supply_wall: str | None
    trace_columns: tuple
    energy_groups: tuple
    stored_terms: tuple
    summary_fields: tuple
    raw: dict  # the definition as read

    @classmethod
    def from_json(cls, text: str, what: str = "the study definition") -> "Study":
        try:
            d = json.loads(text)
            if d.get("format") != FORMAT:
                raise StudyError(f"{what}: format {d.get('format')!r}, this package reads {FORMAT!r}")
            return cls(
                default_step_s=float(d["default_step_s"]),
                trace_rate_hz=float(d["trace_rate_hz"]),
                procedures={p["name"]: p["description"] for p in d["procedures"]},
                stop_reasons={s["name"]: s["description"] for s in d["stop_reasons"]},
                finished_variable=d["finished_variable"],
                supply_nominal=d["supply"]["nominal"],
                supply_ocv=d["supply"]["ocv"],
                supply_wall=d["supply"].get("wall"),
                trace_columns=tuple(Column(c["name"], c["unit"], c["variable"], c["description"])
                                    for c in d["trace_columns"]),
                energy_groups=tuple(Group(g["key"], g["label"], g["kind"], bool(g["in_balance"]), _terms(g["terms"]))
                                    for g in d["energy_groups"]),
                stored_terms=_terms(d["stored_terms"]),
                summary_fields=tuple(d["summary_fields"]),
                raw=d,
            )
        except (ValueError, KeyError, TypeError) as e:
            raise StudyError(f"{what}: not a study definition ({type(e).__name__}: {e})") from None

    @classmethod
    def from_ssp(cls, ssp) -> "Study":
        try:
            with zipfile.ZipFile(ssp) as z:
                text = z.read(ENTRY).decode("utf-8")
        except KeyError:
            raise StudyError(f"{ssp} carries no {ENTRY}: package the system with `evsim package`, "
                             "which writes the study definition into the SSP") from None
        except (OSError, zipfile.BadZipFile) as e:
            raise StudyError(f"{ssp}: {e}") from None
        return cls.from_json(text, f"{ssp}:{ENTRY}")

    @property
    def group_keys(self) -> list:
        return [g.key for g in self.energy_groups]

    @property
    def units(self) -> dict:
        """Trace column -> unit."""
        return {c.name: c.unit for c in self.trace_columns}

    def balance(self, read, source_of) -> Balance:
        """The energy groups, the supply and the residual from the instances' end values.

        read(qualified, required) gives a variable's value (0 for a missing optional one);
        source_of(instance) the FMU it comes from. A group (and the stored terms) is summed
        as the native runner sums it: first over the instances of one FMU per variable
        (motor_1 + motor_2), then across those partial sums in table order; the balance
        then adds the in-balance groups in table order and the stored terms last.
        """
        groups = {g.key: _sum(g.terms, read, source_of) for g in self.energy_groups}
        e_nom = read(self.supply_nominal, True)
        e_ocv = read(self.supply_ocv, True)
        accounted = _fold([groups[g.key] for g in self.energy_groups if g.in_balance]
                          + [_sum(self.stored_terms, read, source_of)])
        residual = (e_ocv - accounted) / e_ocv if e_ocv != 0.0 else 0.0
        return Balance(groups, e_nom, e_ocv, residual)


def _sum(terms, read, source_of) -> float:
    partial = {}  # (FMU, variable) -> running sum, in the order of first appearance
    for t in terms:
        instance, variable = t.variable.split(".", 1)
        key = (source_of(instance), variable)
        value = t.sign * read(t.variable, t.required)
        partial[key] = partial[key] + value if key in partial else value
    return _fold(list(partial.values()))


def _fold(values) -> float:
    """a + b + c ... from the left, starting at the first value (not at 0.0, which would
    turn a -0.0 into 0.0)."""
    if not values:
        return 0.0
    total = values[0]
    for value in values[1:]:
        total += value
    return total
