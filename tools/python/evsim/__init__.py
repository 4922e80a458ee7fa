"""evsim's Python side, for notebooks and scripts: run the study on an SSP's system with the
native runner or the FMPy master, sweep parameters, write the report.

    import evsim
    r = evsim.run("dist/Mamba.ssp", "mamba-seed", procedure="wltc")
    r.summary["consumption_wh_per_km"], r.trace["v"], r.units["v"]

``evsim.write_report`` writes the report (the module ``evsim.report``, hence not that name).
Modules: ``api`` (run, sweep, write_report), ``result`` (Result, read_trace: one run, below
both masters), ``harness`` (the FMPy master, also
``python -m evsim.harness``), ``study`` (the study definition the SSP carries),
``dask_sweep`` (``evsim sweep`` on Dask), ``report`` (the report). docs/python.md.
"""

from .api import find_evsim, run, sweep, write_report
from .errors import EvsimError, FmuError
from .result import Result, read_trace
from .study import Study, StudyError

__all__ = ["run", "sweep", "write_report", "Result", "read_trace", "find_evsim", "Study", "EvsimError",
           "FmuError", "StudyError"]
