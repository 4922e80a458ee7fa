"""An independent FMPy master for dist/Mamba.ssp: the same master algorithm as the native
runner (`evsim range`, tools/evsim), so both must give the same numbers.

The SSP is the only description of the system: the instances, the FMU each one comes
from, the connections and the parameter sets are read from SystemStructure.ssd and its
.ssv files (with fmpy.ssp.ssd.read_ssd; only the connections' ssc:LinearTransformations,
which FMPy 0.3.32 looks for in the wrong namespace, are read here), and the study (trace
columns, energy groups, stop reasons, default step) from the SSP's
resources/evsim-study.json (evsim.study). Each instance is an fmpy.fmi2.FMU2Slave named as
its component (motor_1 and motor_2 share one extracted MotorDrive.fmu).

An FMU that refuses a call or fails raises one evsim.FmuError carrying what the FMU logged
for that call; its warnings go to the `evsim.fmu` logger. Instances that never finished
initialising are freed without fmi2Terminate (which the FMI state machine forbids there).

Master algorithm (that of `evsim range`), fixed communication step h:
  fmi2SetupExperiment(0) for all; parameters (the chosen .ssv, then driver.procedure, then
  the overrides) set before fmi2EnterInitializationMode; enter initialization; one
  exchange (all outputs of all connections read, then all inputs set); exit
  initialization; one exchange; loop { record (1 Hz); if driver.finished: stop; one
  communication step from t by h (stop if an FMU returns fmi2Discard with
  fmi2Terminated); t = k h }.
  The communication step is Gauss-Seidel in the order of the SSD's Elements (driver,
  motor_1, motor_2, vehicle, battery): for each component in turn its inputs are set from
  the latest outputs read from their sources (at t + h for the components already stepped,
  at t for the others), it steps, and its connected outputs are read. master="jacobi"
  gives the earlier scheme instead (every FMU steps with the inputs of the last exchange,
  then one exchange), for comparison. master="loop-solving" is Jacobi as OMSimulator runs
  it: after the steps (and after initialization), the exchange is repeated without a step,
  every output read and every input set, until no connected value changes, which solves
  any algebraic loop (battery <-> motors) by fmi2SetReal/fmi2GetReal at the communication
  point; it acts on the outputs' Get-after-Set values, so it tests that they mean what
  they mean after a step.

The hot loop calls the FMI functions through FMPy's loaded ctypes function pointers (see
Instance.__init__ for why not its public methods) with preallocated value-reference and value arrays: one fmi2SetReal (and Boolean) before and one
fmi2GetReal (and Boolean) after each FMU's fmi2DoStep.

Command line:  python -m evsim.harness dist/Mamba.ssp mamba-seed --procedure wltc [--step 0.1]
               [--max-time S] [--set instance.parameter=value ...] [--out DIR]
"""

from __future__ import annotations

import ctypes
import json
import logging
import math
import os
import shutil
import sys
import tempfile
import time
import weakref
import zipfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    defaultCallbacks,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)

from .errors import EvsimError, FmuError
from .result import Result
from .study import Study

# fmi2Status / fmi2StatusKind
FMI2_WARNING = 1
FMI2_DISCARD = 2
FMI2_LAST_SUCCESSFUL_TIME = 2
FMI2_TERMINATED = 3

FMI2_ERROR = 3
STATUS_NAMES = ["fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending"]

FMU_LOG = logging.getLogger("evsim.fmu")


MASTERS = ("gauss-seidel", "jacobi", "loop-solving")


class HarnessError(EvsimError):
    """The system cannot be run as asked (a name, a value, an SSP the harness cannot read)."""


# ---------------------------------------------------------------------------------------
# Reading the SSP


@dataclass
class SystemStructure:
    components: list  # [(name, source)]
    connections: list  # [(from, output, to, input)]
    parameter_sets: dict  # name -> [(instance.parameter, type, text)]
    # per connection: (factor, offset) of its ssc:LinearTransformation, end = factor * start + offset
    transforms: list = field(default_factory=list)
    # the system's own connectors fed by a component (evsim swap's observables):
    # name -> (instance, variable, factor, offset)
    observables: dict = field(default_factory=dict)
    # values the SSP gives for variables its FMUs lack (evsim swap --nominal-energy):
    # instance.variable -> (value, unit, source)
    given: dict = field(default_factory=dict)


STUDY_ANNOTATION = "org.evsim.study"  # tools/evsim/src/ssp.rs, STUDY_ANNOTATION


def _read_study_annotation(ssp_path: str):
    """(observables, given) of the system's study annotation, which evsim swap writes: the
    observables --no-observables left out of the system connectors, name -> (instance,
    variable, factor, offset), and the values the user gave for variables the FMU lacks."""
    with zipfile.ZipFile(ssp_path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    observables, given = {}, {}
    for a in root.findall("ssd:System/ssd:Annotations/*", _NS):
        if a.tag.split("}")[-1] != "Annotation" or a.get("type") != STUDY_ANNOTATION:
            continue
        for e in a.iter():
            kind = e.tag.split("}")[-1]
            if kind == "Observable":
                observables[e.get("name")] = (e.get("startElement"), e.get("startConnector"),
                                              float(e.get("factor", "1")), float(e.get("offset", "0")))
            elif kind == "Given":
                given[e.get("name")] = (float(e.get("value")), e.get("unit", ""), e.get("source", ""))
    return observables, given


def _read_transformations(ssp_path: str) -> list:
    """(factor, offset) of each connection's ssc:LinearTransformation, in document order
    ((1, 0) without one): FMPy's read_ssd looks for it as ssd:LinearTransformation and so
    never finds it."""
    with zipfile.ZipFile(ssp_path) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    transforms = []
    for c in root.find("ssd:System", _NS).findall("ssd:Connections/ssd:Connection", _NS):
        factor, offset = 1.0, 0.0
        for t in c:
            kind = t.tag.split("}")[1]
            if kind == "LinearTransformation":
                factor, offset = float(t.get("factor", "1")), float(t.get("offset", "0"))
            elif kind.endswith("Transformation"):
                raise HarnessError(f"connection {c.get('startElement')}.{c.get('startConnector')}: ssc:{kind} is not supported")
        transforms.append((factor, offset))
    return transforms


def _add_binding(sets: dict, binding_values, element: str | None, prefix: str):
    """Adds one binding's values to the sets by name, as evsim does (tools/evsim/src/ssp.rs,
    named_parameter_sets): qualified names, a later binding replacing an earlier value."""
    for name, values in binding_values:
        entries = sets.setdefault(name, {})
        for pname, typ, text in values:
            qualified = f"{element}.{prefix}{pname}" if element else f"{prefix}{pname}"
            entries[qualified] = (typ, text)


def _as_lists(sets: dict) -> dict:
    return {name: [(q, typ, text) for q, (typ, text) in entries.items()] for name, entries in sets.items()}


_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}


def read_ssp(ssp_path: str) -> SystemStructure:
    """The system of an SSP, as FMPy's read_ssd reads it (plus the transformations)."""
    from fmpy.ssp.ssd import read_ssd, Component

    try:
        try:
            ssd = read_ssd(ssp_path, validate=True)
        except Exception:  # an SSD that the XSD refuses is still worth running
            ssd = read_ssd(ssp_path, validate=False)
        transforms = _read_transformations(ssp_path)
        annotated, given = _read_study_annotation(ssp_path)
    except HarnessError:
        raise
    except Exception as e:
        raise HarnessError(f"{ssp_path}: cannot read the system ({type(e).__name__}: {e})") from None
    system = ssd.system
    if len(transforms) != len(system.connections):
        raise HarnessError("the SSD's connections and their transformations do not line up")
    elements = [e for e in system.elements if isinstance(e, Component)]
    components = [(e.name, e.source) for e in elements]
    connections, kept, observables = [], [], dict(annotated)
    for c, (factor, offset) in zip(system.connections, transforms):
        if c.startElement is None:
            raise HarnessError(f"connection from the system connector {c.startConnector} is not supported")
        if c.endElement is None:  # a system connector fed by a component: evsim swap's observables
            observables[c.endConnector] = (c.startElement, c.startConnector, factor, offset)
        else:
            connections.append((c.startElement, c.startConnector, c.endElement, c.endConnector))
            kept.append((factor, offset))
    sets = {}
    # Component-level bindings first, then the system's (which SSP 1.0 gives precedence).
    for element, bindings in [(e.name, e.parameterBindings) for e in elements] + [(None, system.parameterBindings)]:
        for binding in bindings:
            values = [(ps.name, [(p.name, p.type, p.value) for p in ps.parameters]) for ps in binding.parameterValues]
            _add_binding(sets, values, element, binding.prefix or "")
    return SystemStructure(components, connections, _as_lists(sets), kept, observables, given)


# ---------------------------------------------------------------------------------------
# The loaded system


def _log(env, instance_name, status, category, fmt, arg):
    # fmi2CallbackLogger is variadic, which ctypes cannot receive. Our FMUs call it as
    # logger(env, name, status, category, "%s", text), and on the x86-64 and AArch64 Linux
    # C ABIs a variadic pointer argument arrives where a sixth fixed one would: so the text
    # is read from there when the format is exactly "%s" (and only then: another FMU's
    # format is shown as it is, its arguments unread).
    if fmt == b"%s" and arg:
        message = ctypes.string_at(arg)
    else:
        message = fmt or b""
    instance = _BY_NAME.get((instance_name or b"").decode("utf-8", "replace"))
    if instance is not None:
        instance.log(status, category, message)
    else:
        FMU_LOG.info("%s: %s", (instance_name or b"").decode("utf-8", "replace"),
                     message.decode("utf-8", "replace"))


# One set of callbacks for every instance of this module, alive as long as the process
# (an FMU may keep the pointer until fmi2FreeInstance). Not FMPy's defaultCallbacks: their
# C proxy (fmpy.logging.addLoggerProxy) has one process-wide target that FMPy's own
# simulate_fmu re-points to callbacks it then frees, which crashed the test process.
_LOGGER_TYPE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                                ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p)
_LOGGER = _LOGGER_TYPE(_log)
_BY_NAME = weakref.WeakValueDictionary()  # instance name -> Instance (the latest of a name)
_CALLBACKS = fmi2CallbackFunctions()
_CALLBACKS.logger = ctypes.cast(_LOGGER, fmi2CallbackLoggerTYPE)
_CALLBACKS.allocateMemory = defaultCallbacks.allocateMemory
_CALLBACKS.freeMemory = defaultCallbacks.freeMemory


def _hold_pythonfmu_namespace(unzip_dir):
    """PythonFMU 0.7.0's fmi2Instantiate releases one reference to its script module's
    namespace that it never took (findClass decrefs PyModule_GetDict's borrowed result). A
    namespace only its module holds is then freed under the live module, and the next garbage
    collection or import crashes the process. So the module is imported here first, as
    PythonFMU would import it (by the name in resources/slavemodule.txt, from resources/),
    and given the one reference each instantiation will take."""
    import importlib

    resources = os.path.join(unzip_dir, "resources")
    with open(os.path.join(resources, "slavemodule.txt"), encoding="utf-8") as f:
        module_name = f.readline().strip()
    sys.path.insert(0, resources)
    try:
        module = importlib.import_module(module_name)
    finally:
        sys.path.remove(resources)
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(module.__dict__))


def _c_array(ctype, values):
    return (ctype * max(1, len(values)))(*values)


class Instance:
    """One FMU instance with its exchange buffers and its log."""

    def __init__(self, name, md, unzip_dir, source):
        self.name = name
        self.md = md
        self.source = source  # the FMU it comes from, as the SSD names it
        self.vars = {v.name: v for v in md.modelVariables}
        self.initialized = False  # fmi2ExitInitializationMode succeeded
        self.failed = False  # a call returned fmi2Error or fmi2Fatal
        self.errors = []  # what the FMU logged as an error, not yet reported
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzip_dir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        # FMPy's own callbacks, whose C proxy (it formats the variadic message) calls
        # _log, which finds this instance by its name: the FMU's errors become the
        # FmuError's message, everything else goes to the `evsim.fmu` logger.
        _BY_NAME[name] = self
        if (md.generationTool or "").startswith("PythonFMU 0.7.0"):
            try:
                _hold_pythonfmu_namespace(unzip_dir)
            except Exception as e:  # noqa: BLE001 - the script's own import error, as PythonFMU would meet it
                raise self.error("fmi2Instantiate", None, f"importing the PythonFMU script: {e}") from None
        try:
            self.slave.instantiate(visible=False, callbacks=_CALLBACKS, loggingOn=False)
        except Exception as e:
            raise self.error("fmi2Instantiate", None, str(e)) from None
        # FMPy's loaded ctypes functions, not its public fmi2GetReal & co.: those wrap every
        # call in Python (_call: a dict lookup, the optional call logger, a status check
        # that raises on fmi2Discard, the normal end of a depletion run). One WLTC (5 runs,
        # medians): 0.93-0.95 s through these, 1.06-1.09 s through the public methods.
        f = self.slave._functions
        self._get_real = f["fmi2GetReal"]
        self._set_real = f["fmi2SetReal"]
        self._get_boolean = f["fmi2GetBoolean"]
        self._set_boolean = f["fmi2SetBoolean"]
        self._get_integer = f["fmi2GetInteger"]
        self._do_step = f["fmi2DoStep"]
        self.c = self.slave.component
        # exchange slots, filled by System
        self.real_out, self.bool_out, self.real_in, self.bool_in = [], [], [], []
        self._one_vr = (fmi2ValueReference * 1)()
        self._one_real = (fmi2Real * 1)()
        self._one_bool = (fmi2Boolean * 1)()
        self._one_int = (fmi2Integer * 1)()

    @staticmethod
    def slot(vrs, vr):
        if vr in vrs:
            return vrs.index(vr)
        vrs.append(vr)
        return len(vrs) - 1

    def freeze(self):
        """Allocates the ctypes arrays once the slots are known."""
        self.n_real_out, self.n_bool_out = len(self.real_out), len(self.bool_out)
        self.n_real_in, self.n_bool_in = len(self.real_in), len(self.bool_in)
        self.real_out_vr = _c_array(fmi2ValueReference, self.real_out)
        self.bool_out_vr = _c_array(fmi2ValueReference, self.bool_out)
        self.real_in_vr = _c_array(fmi2ValueReference, self.real_in)
        self.bool_in_vr = _c_array(fmi2ValueReference, self.bool_in)
        self.real_out_val = (fmi2Real * max(1, self.n_real_out))()
        self.bool_out_val = (fmi2Boolean * max(1, self.n_bool_out))()
        self.real_in_val = (fmi2Real * max(1, self.n_real_in))()
        self.bool_in_val = (fmi2Boolean * max(1, self.n_bool_in))()

    def log(self, status, category, message):
        text = (message or b"").decode("utf-8", "replace")
        if status >= FMI2_ERROR:
            self.errors.append(text)
            FMU_LOG.debug("%s [%s] %s", self.name, (category or b"").decode(), text)
        elif status >= FMI2_WARNING:
            FMU_LOG.warning("%s: %s", self.name, text)
        else:
            FMU_LOG.info("%s: %s", self.name, text)

    def error(self, call, status, fallback=None, where=None) -> FmuError:
        """The FmuError of a failed call: what the FMU logged for it (else `fallback`, else
        the status), after `where` (default: the instance's name)."""
        messages, self.errors = self.errors, []
        if status is None or status >= FMI2_ERROR:
            self.failed = True
        name = STATUS_NAMES[status] if status is not None and 0 <= status < len(STATUS_NAMES) else str(status)
        detail = "; ".join(messages) or fallback or f"{call} returned {name} (the FMU logged nothing)"
        return FmuError(f"{where or self.name}: {detail}", instance=self.name, call=call, status=name, messages=messages)

    def check(self, call, status):
        if status > FMI2_WARNING:
            raise self.error(call, status)

    def call(self, name, method, *args, **kwargs):
        """One of FMPy's FMU2Slave methods (which raise FMICallException on an error)."""
        try:
            return method(*args, **kwargs)
        except FMICallException as e:
            raise self.error(name, e.status) from None

    # single values, by name
    def variable(self, var):
        v = self.vars.get(var)
        if v is None:
            raise HarnessError(f"{self.name}: no variable '{var}' in {self.md.coSimulation.modelIdentifier}.fmu")
        return v

    def real(self, var):
        self._one_vr[0] = self.variable(var).valueReference
        self.check("fmi2GetReal", self._get_real(self.c, self._one_vr, 1, self._one_real))
        return self._one_real[0]

    def boolean(self, var):
        self._one_vr[0] = self.variable(var).valueReference
        self.check("fmi2GetBoolean", self._get_boolean(self.c, self._one_vr, 1, self._one_bool))
        return self._one_bool[0] != 0

    def integer(self, var):
        self._one_vr[0] = self.variable(var).valueReference
        self.check("fmi2GetInteger", self._get_integer(self.c, self._one_vr, 1, self._one_int))
        return self._one_int[0]

    def value(self, var):
        """Any scalar as a float (Real, Integer, Enumeration, Boolean)."""
        t = self.variable(var).type
        if t == "Real":
            return self.real(var)
        if t in ("Integer", "Enumeration"):
            return float(self.integer(var))
        if t == "Boolean":
            return 1.0 if self.boolean(var) else 0.0
        raise HarnessError(f"{self.name}.{var}: type {t} has no numeric value")

    def set_value(self, var, typ, text):
        """Sets a parameter from its text as in an .ssv / --set (as `evsim range --set` reads it)."""
        v = self.variable(var)
        if v.causality not in ("parameter", "input"):
            raise HarnessError(f"{self.name}.{var} is a variable of causality '{v.causality}', not a parameter")
        text = str(text).strip()
        vr = [v.valueReference]
        s = self.slave
        try:
            number = float(text) if v.type == "Real" else int(text) if v.type == "Integer" else None
        except ValueError:
            raise HarnessError(f"{self.name}.{var} = '{text}' is not a number") from None
        if v.type == "Real":
            self.call("fmi2SetReal", s.setReal, vr, [number])
        elif v.type == "Integer":
            self.call("fmi2SetInteger", s.setInteger, vr, [number])
        elif v.type == "Boolean":
            if text not in ("true", "false", "1", "0"):
                raise HarnessError(f"{self.name}.{var} = '{text}' is not true or false")
            self.call("fmi2SetBoolean", s.setBoolean, vr, [text in ("true", "1")])
        elif v.type == "String":
            self.call("fmi2SetString", s.setString, vr, [text])
        elif v.type == "Enumeration":
            items = v.declaredType.items if v.declaredType is not None else []
            index = None
            for item in items:
                if item.name == text:
                    index = int(item.value)
            if index is None:
                try:
                    index = int(text)
                except ValueError:
                    raise HarnessError(
                        f"{self.name}.{var} = '{text}' is not one of {', '.join(i.name for i in items)}"
                    ) from None
            self.call("fmi2SetInteger", s.setInteger, vr, [index])
        else:
            raise HarnessError(f"{self.name}.{var}: unsupported type {v.type}")


class System:
    def __init__(self, ssp_path, parameter_set, procedure=None, sets=None):
        self.dir = tempfile.mkdtemp(prefix="harness-")
        try:
            self._load(ssp_path, parameter_set, procedure, sets or {})
        except BaseException:
            self.close()
            raise

    def _load(self, ssp_path, parameter_set, procedure, sets):
        self.study = Study.from_ssp(ssp_path)
        ssd = read_ssp(ssp_path)
        if parameter_set not in ssd.parameter_sets:
            raise HarnessError(
                f"no parameter set '{parameter_set}' in {ssp_path}; it has: {', '.join(ssd.parameter_sets)}"
            )
        with zipfile.ZipFile(ssp_path) as z:
            z.extractall(self.dir)
        unpacked = {}
        self.instances = []
        for index, (name, source) in enumerate(ssd.components):
            if source not in unpacked:
                target = os.path.join(self.dir, f"fmu-{index}")
                with zipfile.ZipFile(os.path.join(self.dir, source)) as z:
                    z.extractall(target)
                unpacked[source] = (target, read_model_description(target, validate=False))
            target, md = unpacked[source]
            self.instances.append(Instance(name, md, target, source))
        self.by_name = {i.name: i for i in self.instances}

        # connections -> (from instance, from slot, to instance, to slot, boolean)
        links = []
        for (fi, fo, ti, tin), (factor, offset) in zip(ssd.connections, ssd.transforms):
            a, b = self.instance(fi), self.instance(ti)
            src, dst = a.variable(fo), b.variable(tin)
            boolean = src.type == "Boolean"
            if boolean != (dst.type == "Boolean"):
                raise HarnessError(f"{fi}.{fo} -> {ti}.{tin}: Boolean connected to non-Boolean")
            if src.type not in ("Real", "Boolean") or dst.type not in ("Real", "Boolean"):
                raise HarnessError(f"{fi}.{fo} -> {ti}.{tin}: only Real and Boolean connections")
            if boolean and (factor, offset) != (1.0, 0.0):
                raise HarnessError(f"{fi}.{fo} -> {ti}.{tin}: a LinearTransformation on a Boolean connection")
            if boolean:
                links.append((a, Instance.slot(a.bool_out, src.valueReference), b, Instance.slot(b.bool_in, dst.valueReference), True, None))
            else:
                t = None if (factor, offset) == (1.0, 0.0) else (factor, offset)
                links.append((a, Instance.slot(a.real_out, src.valueReference), b, Instance.slot(b.real_in, dst.valueReference), False, t))
        for i in self.instances:
            i.freeze()
        for i in self.instances:  # each instance's incoming links: (source values, slot, my slot)
            i.real_links = [(a.real_out_val, fs, ts) for (a, fs, b, ts, bo, t) in links if b is i and not bo and t is None]
            i.real_transformed = [(a.real_out_val, fs, ts, t[0], t[1]) for (a, fs, b, ts, bo, t) in links
                                  if b is i and not bo and t is not None]
            i.bool_links = [(a.bool_out_val, fs, ts) for (a, fs, b, ts, bo, t) in links if b is i and bo]
        for name, (inst, var, _, _) in ssd.observables.items():
            v = self.instance(inst).variable(var)
            if v.causality not in ("output", "calculatedParameter", "parameter"):
                raise HarnessError(f"system connector {name}: {inst}.{var} is not an output")
        self.observables = ssd.observables
        self.given = ssd.given

        # parameters: the set, then driver.procedure, then the overrides
        assignments = [(q, typ, text) for (q, typ, text) in ssd.parameter_sets[parameter_set]]
        if procedure is not None:
            assignments.append(("driver.procedure", "Enumeration", procedure))
        for q, text in (sets.items() if isinstance(sets, dict) else sets):
            inst, var = q.split(".", 1)
            v = self.instance(inst).variable(var)
            if v.causality != "parameter":
                raise HarnessError(f"--set {q}={text}: '{var}' is not a parameter (causality {v.causality})")
            if isinstance(text, bool):
                text = "true" if text else "false"
            assignments.append((q, v.type, text))

        for i in self.instances:
            i.call("fmi2SetupExperiment", i.slave.setupExperiment, startTime=0.0)
        for q, typ, text in assignments:
            inst, var = q.split(".", 1)
            self.instance(inst).set_value(var, typ, text)
        for i in self.instances:
            i.call("fmi2EnterInitializationMode", i.slave.enterInitializationMode)
        self.exchange()
        for i in self.instances:
            i.call("fmi2ExitInitializationMode", i.slave.exitInitializationMode)
            i.initialized = True
        self.exchange()
        self.time = 0.0
        self.sweeps = 0  # exchange sweeps of the loop-solving master, for its statistics

    def instance(self, name):
        i = self.by_name.get(name)
        if i is None:
            raise HarnessError(f"the system has no instance '{name}' (instances: {', '.join(self.by_name)})")
        return i

    @staticmethod
    def read_outputs(i):
        """Reads the outputs of instance i that feed connections."""
        if i.n_real_out:
            st = i._get_real(i.c, i.real_out_vr, i.n_real_out, i.real_out_val)
            if st > FMI2_WARNING:
                i.check("fmi2GetReal", st)
        if i.n_bool_out:
            st = i._get_boolean(i.c, i.bool_out_vr, i.n_bool_out, i.bool_out_val)
            if st > FMI2_WARNING:
                i.check("fmi2GetBoolean", st)

    @staticmethod
    def write_inputs(i):
        """Sets the inputs of instance i from the outputs last read from their sources."""
        if i.n_real_in:
            dst = i.real_in_val
            for src, fs, ts in i.real_links:
                dst[ts] = src[fs]
            for src, fs, ts, factor, offset in i.real_transformed:
                dst[ts] = factor * src[fs] + offset
            st = i._set_real(i.c, i.real_in_vr, i.n_real_in, dst)
            if st > FMI2_WARNING:
                i.check("fmi2SetReal", st)
        if i.n_bool_in:
            dst = i.bool_in_val
            for src, fs, ts in i.bool_links:
                dst[ts] = src[fs]
            st = i._set_boolean(i.c, i.bool_in_vr, i.n_bool_in, dst)
            if st > FMI2_WARNING:
                i.check("fmi2SetBoolean", st)

    def exchange(self):
        """Every connection at once: all outputs read, then all inputs set."""
        for i in self.instances:
            self.read_outputs(i)
        for i in self.instances:
            self.write_inputs(i)

    def solve_loops(self, max_sweeps=50):
        """Repeats the exchange (no step) until every connected output reads the same as in
        the sweep before; returns the number of sweeps. The values must settle bitwise or
        within 1e-12 relative (a loop's fixed point); HarnessError if they do not."""
        previous = None
        for sweep in range(1, max_sweeps + 1):
            for i in self.instances:
                self.read_outputs(i)
            values = [(list(i.real_out_val[:i.n_real_out]), list(i.bool_out_val[:i.n_bool_out]))
                      for i in self.instances]
            if previous is not None and all(
                    b == pb and all(x == px or abs(x - px) <= 1e-12 * max(abs(x), abs(px)) for x, px in zip(r, pr))
                    for (r, b), (pr, pb) in zip(values, previous)):
                return sweep
            previous = values
            for i in self.instances:
                self.write_inputs(i)
        raise HarnessError(f"the exchange at t = {self.time} s did not settle in {max_sweeps} sweeps")

    def _do_step(self, i, t, h):
        """Steps instance i; returns the stop time if it terminated, else None."""
        st = i._do_step(i.c, t, h, 1)
        if st == FMI2_DISCARD:
            if i.call("fmi2GetBooleanStatus", i.slave.getBooleanStatus, FMI2_TERMINATED):
                i.errors.clear()  # the FMU said why it stopped; the run ends there
                try:
                    return i.slave.getRealStatus(FMI2_LAST_SUCCESSFUL_TIME)
                except FMICallException:
                    return t + h
            # a discard without termination: the step goes on, as in the native runner
        elif st > FMI2_WARNING:
            raise i.error("fmi2DoStep", st, where=f"{i.name} at t = {t} s")
        return None

    def step(self, h, master="gauss-seidel"):
        """One communication step from time by h; returns the stop time if an FMU
        terminated (the earliest), else None."""
        stop = None
        t = self.time
        jacobi = master in ("jacobi", "loop-solving")
        for i in self.instances:
            if not jacobi:
                self.write_inputs(i)
            ts = self._do_step(i, t, h)
            if ts is not None:
                stop = ts if stop is None else min(stop, ts)
            if not jacobi:
                self.read_outputs(i)
        if master == "loop-solving":
            self.sweeps += self.solve_loops()
        elif jacobi:
            self.exchange()
        self.time = t + h
        return stop

    def real(self, qualified):
        """instance.variable: the system connector of that name if the SSD has one (through
        its transformation), else the component's variable."""
        if qualified in self.observables:
            inst, var, factor, offset = self.observables[qualified]
            return factor * self.instance(inst).real(var) + offset
        inst, var = qualified.split(".", 1)
        if qualified in self.given and var not in self.instance(inst).vars:
            return self.given[qualified][0]  # the SSP gives it: the FMU has none
        return self.instance(inst).real(var)

    def real_or_zero(self, qualified):
        try:
            return self.real(qualified)
        except HarnessError:
            return 0.0

    def value_or_zero(self, qualified):
        """The value, or 0 where the system has no such instance or variable (a trace column
        of the study's that this system lacks, as the native runner writes it)."""
        try:
            if qualified in self.observables and self.instance(self.observables[qualified][0]).variable(
                    self.observables[qualified][1]).type == "Real":
                return self.real(qualified)
            inst, var = qualified.split(".", 1)
            return self.instance(inst).value(var)
        except HarnessError:
            return 0.0

    def boolean(self, qualified):
        if qualified in self.observables:
            inst, var, _, _ = self.observables[qualified]
            return self.instance(inst).boolean(var)
        inst, var = qualified.split(".", 1)
        return self.instance(inst).boolean(var)

    def enumeration_item(self, qualified):
        """The item name of an enumeration variable, or None."""
        inst, var = qualified.split(".", 1)
        try:
            i = self.instance(inst)
            v = i.variable(var)
            k = i.integer(var)
        except HarnessError:
            return None
        if v.type != "Enumeration" or v.declaredType is None:
            return None
        return next((item.name for item in v.declaredType.items if int(item.value) == k), None)

    def close(self):
        # fmi2Terminate only where FMI 2.0 allows it: after initialisation and no error.
        for i in getattr(self, "instances", []):
            if i.initialized and not i.failed:
                try:
                    i.call("fmi2Terminate", i.slave.terminate)
                except FmuError as e:
                    FMU_LOG.warning("%s", e)
            try:
                # fmi2FreeInstance only: FMPy's freeInstance() also dlcloses the library, and an
                # FMU that runs Python in this process (PythonFMU) leaves objects behind whose
                # code is in that library; the garbage collector then crashes the process.
                i.slave.fmi2FreeInstance(i.slave.component)
            except Exception as e:  # noqa: BLE001 - freeing must not hide the run's own error
                FMU_LOG.warning("%s: fmi2FreeInstance: %s", i.name, e)
        shutil.rmtree(self.dir, ignore_errors=True)


# ---------------------------------------------------------------------------------------
# Energies and the run (as the native runner)


def energies(system: System):
    """The study's energy groups, supply and residual at the end of the run (a study.Balance,
    in J), summed as the native runner sums them."""

    def read(qualified, required):
        return system.real(qualified) if required else system.real_or_zero(qualified)

    def source_of(name):
        # A term of an instance this system lacks (the cabin's in a system without one) reads
        # as 0; it is a family of its own.
        i = system.by_name.get(name)
        return i.source if i is not None else name

    return system.study.balance(read, source_of)


def _mark(t, s):
    return {"time_s": t, "distance_km": s / 1000.0} if t >= 0.0 else None


def run(
    ssp_path,
    parameter_set,
    procedure=None,
    step=None,
    sets=None,
    max_time=None,
    trace=False,
    trace_extra=(),
    progress=False,
    master="gauss-seidel",
):
    """Runs the system like `evsim range`; returns the keys of summary.json.

    step: the communication step in s (default: the study's default_step_s).
    sets: {"instance.param": value} (or a list of pairs), applied after the parameter set.
    max_time: stop after this much simulated time even if nothing ended the run
    (None: 1e6 s, as `evsim range`).
    trace: also return "trace", the 1 Hz rows of trace.csv as a dict of column lists (and
    "trace_units", column -> unit);
    trace_extra: further "instance.variable" columns (any numeric type, e.g. driver.segment).
    master: "gauss-seidel" (as `evsim range`), "jacobi" or "loop-solving" (Jacobi, with the
    exchange at each communication point repeated until it settles, as OMSimulator; the
    summary then has "exchange_sweeps", the sweeps per communication step on average).
    """
    if master not in MASTERS:
        raise HarnessError(f"master '{master}' is none of {', '.join(MASTERS)}")
    if max_time is None:
        max_time = 1e6  # the native runner's default
    started = time.perf_counter()
    system = System(str(ssp_path), parameter_set, procedure, sets)
    try:
        if master == "loop-solving":
            system.solve_loops()
        study = system.study
        h = study.default_step_s if step is None else float(step)
        if not (h > 0.0 and math.isfinite(h)):
            raise HarnessError(f"--step {step} must be a positive number of seconds "
                               f"(the default is {study.default_step_s} s)")
        columns = [c.name for c in study.trace_columns] + list(trace_extra)
        sources = [c.variable for c in study.trace_columns[1:]] + list(trace_extra)
        units = {c.name: c.unit for c in study.trace_columns}
        for q in trace_extra:
            inst, var = q.split(".", 1)
            units[q] = system.instance(inst).variable(var).unit or ""
        next_rate = 1.0 / study.trace_rate_hz
        rows = []
        next_sample = 0.0
        finished_inst, finished_var = system.observables.get(
            study.finished_variable, tuple(study.finished_variable.split(".", 1)))[:2]
        driver = system.instance(finished_inst)
        finished_vr = (fmi2ValueReference * 1)(driver.variable(finished_var).valueReference)
        finished_val = (fmi2Boolean * 1)()
        get_boolean, dc = driver._get_boolean, driver.c
        fmu_stop = None
        stopped_by_max_time = False
        k = 0
        last_progress = time.perf_counter()
        while True:
            if system.time + 0.5 * h >= next_sample:
                if trace:
                    # the row's own simulated time (k h, rounded to the ns as the native runner)
                    rows.append([round(system.time * 1e9) / 1e9] + [system.value_or_zero(q) for q in sources])
                next_sample = (math.floor((system.time + 0.5 * h) / next_rate) + 1.0) * next_rate
                if progress and time.perf_counter() - last_progress > 2.0:
                    last_progress = time.perf_counter()
                    print(
                        f"\r  t = {system.time:8.0f} s  s = {system.real_or_zero('vehicle.s') / 1000:7.2f} km"
                        f"  soc = {system.real_or_zero('battery.soc'):5.3f}",
                        end="",
                        file=sys.stderr,
                        flush=True,
                    )
            driver.check("fmi2GetBoolean", get_boolean(dc, finished_vr, 1, finished_val))
            if finished_val[0]:
                break
            if system.time >= max_time:
                stopped_by_max_time = True
                break
            t = system.step(h, master)
            if t is not None:
                fmu_stop = t
                break
            k += 1
            system.time = k * h
        if progress:
            print(file=sys.stderr)

        balance = energies(system)
        e_nom, e_ocv = balance.e_nom, balance.e_ocv
        r = system.real

        def optional_mark(t, s):  # the driver's marks are extras of our Driver.fmu
            try:
                return _mark(r(t), r(s))
            except HarnessError:
                return None

        depleted = optional_mark("driver.t_depleted", "driver.s_depleted")
        break_off = optional_mark("driver.t_break_off", "driver.s_break_off")
        finished = optional_mark("driver.t_finished", "driver.s_finished")
        if fmu_stop is not None:
            # the others stepped to the end of the step: take the distance back to the stop
            s_stop = r("vehicle.s") - r("vehicle.v") * (system.time - fmu_stop)
            stop_reason, end = "depleted", (fmu_stop, s_stop / 1000.0)
        elif finished is not None and depleted is not None and abs(finished["time_s"] - depleted["time_s"]) < 1e-9:
            stop_reason, end = "depleted", (depleted["time_s"], depleted["distance_km"])
        elif finished is not None and break_off is not None and abs(finished["time_s"] - break_off["time_s"]) < 1e-9:
            stop_reason, end = "break_off", (break_off["time_s"], break_off["distance_km"])
        elif stopped_by_max_time:  # as the native runner: a --max-time stop says so
            stop_reason, end = "max_time", (system.time, r("vehicle.s") / 1000.0)
        elif finished is not None:
            stop_reason, end = "end_of_procedure", (finished["time_s"], finished["distance_km"])
        else:
            stop_reason, end = "end_of_procedure", (system.time, r("vehicle.s") / 1000.0)
        if stop_reason not in study.stop_reasons:
            raise HarnessError(f"the study defines no stop reason '{stop_reason}' "
                               f"(it has: {', '.join(study.stop_reasons)})")
        driving_time_s, range_km = end

        def kwh(j):
            return j / 3.6e6

        try:  # a battery without the wall energy (a vendor's) leaves the wall figures null
            e_wall = r(study.supply_wall) if study.supply_wall else None
        except HarnessError:
            e_wall = None

        summary = {
            "procedure": system.enumeration_item("driver.procedure") or "unknown",
            "parameter_set": parameter_set,
            "stop_reason": stop_reason,
            "range_km": range_km,
            "driving_time_s": driving_time_s,
            "average_speed_kmh": range_km / (driving_time_s / 3600.0) if driving_time_s > 0 else 0.0,
            "consumption_wh_per_km": kwh(e_ocv) * 1000.0 / range_km if range_km > 0 else 0.0,
            "consumption_wall_wh_per_km": None if e_wall is None
            else kwh(e_wall) * 1000.0 / range_km if range_km > 0 else 0.0,
            "macro_step_s": h,
            "wall_time_s": time.perf_counter() - started,
            "simulated_time_s": system.time,
            "nominal_energy_kwh": kwh(e_nom),
            "ocv_energy_kwh": kwh(e_ocv),
            "wall_energy_kwh": None if e_wall is None else kwh(e_wall),
            "energy_balance_residual": balance.residual,
            "break_off": break_off,
            "depleted": depleted,
            "energy_kwh": {g.key: kwh(balance.groups[g.key]) for g in study.energy_groups},
            "energy_groups": [{"key": g.key, "label": g.label, "kind": g.kind} for g in study.energy_groups],
            "given": [{"variable": k, "value": v, "unit": u, "source": src}
                      for k, (v, u, src) in system.given.items()],
        }
        if master == "loop-solving":
            summary["exchange_sweeps"] = system.sweeps / max(k, 1)
        if trace:
            summary["trace"] = {c: [row[j] for row in rows] for j, c in enumerate(columns)}
            summary["trace_units"] = {c: units[c] for c in columns}
        return summary
    finally:
        system.close()


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m evsim.harness",
        description="Runs an SSP's system with the FMPy master (the algorithm of `evsim range`) "
                    "and prints summary.json's keys.")
    ap.add_argument("ssp", help="the system, e.g. dist/Mamba.ssp")
    ap.add_argument("parameter_set", help="a parameter set of the SSP, e.g. mamba-seed")
    ap.add_argument("--procedure", help="wltc, city, consecutive, stp or custom (default: the set's)")
    ap.add_argument("--step", type=float, help="communication step, s (default: the study's)")
    ap.add_argument("--max-time", type=float, help="stop after this much simulated time, s")
    ap.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAM=VALUE",
                    help="a parameter value after the set's (repeatable)")
    ap.add_argument("--master", choices=MASTERS, default="gauss-seidel",
                    help="the coupling scheme (default: gauss-seidel, as evsim range)")
    ap.add_argument("--out", help="also write DIR/summary.json and DIR/trace.csv (as evsim range)")
    args = ap.parse_args(argv)
    try:
        sets = []
        for s in args.set:
            if "=" not in s:
                raise HarnessError(f"--set {s} is not instance.parameter=value")
            sets.append(tuple(s.split("=", 1)))
        summary = run(args.ssp, args.parameter_set, args.procedure, args.step, sets, args.max_time,
                      trace=args.out is not None, progress=True, master=args.master)
        if args.out is not None:
            Result.from_harness(summary).save(args.out)
            summary.pop("trace"), summary.pop("trace_units")
    except EvsimError as e:
        sys.exit(f"harness: {e}")
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
