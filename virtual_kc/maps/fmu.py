"""An FMI 2.0 co-simulation FMU from K&C maps (issue 31, part 2; docs/fmu.md).

:func:`build_fmu` writes the FMU archive:

- ``modelDescription.xml``: the inputs (each grid axis, then each wheel's wheel-centre wrench) and
  the outputs (each wheel's pose and channels, :data:`virtual_kc.maps.maps.OUTPUTS`), with units;
- ``sources/kc_fmu.c`` (the interpolation and the FMI 2.0 functions, package data of
  :mod:`virtual_kc.maps`), ``sources/kc_solve.h`` (the model's equations and their Newton solve,
  package data too) and ``sources/kc_data.h`` (the grid and the node table, generated here; with
  the model, its equations' arrays, :mod:`.equations`);
- ``binaries/linux64/<modelIdentifier>.so``, compiled at export with the system's C compiler
  (``cc``/``gcc``, or ``$CC``).

The FMU is quasi-static: the outputs are a function of the current inputs (direct feedthrough,
no states), evaluated on ``fmi2DoStep`` and whenever an output is read after an input changed. With
the model's equations on, the last solved state is only where the next solve starts from.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .. import __version__
from .maps import DERIVED_OUTPUTS, LOADS, OUTPUTS, STORED_OUTPUTS, Maps, cross_stored, side_signs

TEMPLATE = Path(__file__).resolve().parent / "kc_fmu.c"
SOLVER = Path(__file__).resolve().parent / "kc_solve.h"
PLATFORM = "linux64"

_OUTPUT_UNITS = {"centre_x_mm": "mm", "centre_y_mm": "mm", "centre_z_mm": "mm", "q_x": "1", "q_y": "1", "q_z": "1",
                 "q_w": "1", "dX_mm": "mm", "dY_mm": "mm", "dZ_mm": "mm", "dCamber_deg": "deg", "dSWA_deg": "deg",
                 "dToe_deg": "deg", "dTrack_mm": "mm", "dWheelbase_mm": "mm"}
_OUTPUT_TEXT = {
    "centre_x_mm": "wheel centre x (vehicle frame, X forward)", "centre_y_mm": "wheel centre y (Y left)",
    "centre_z_mm": "wheel centre z (Z up)",
    "q_x": "wheel frame orientation, unit quaternion x", "q_y": "quaternion y", "q_z": "quaternion z",
    "q_w": "quaternion w (>= 0 at the nodes)",
    "dX_mm": "wheel-centre displacement X", "dY_mm": "wheel-centre displacement Y",
    "dZ_mm": "wheel-centre displacement Z", "dCamber_deg": "camber change, positive top outward",
    "dSWA_deg": "side view angle change, positive top rearward", "dToe_deg": "toe change, positive toe-in",
    "dTrack_mm": "outward wheel-centre displacement", "dWheelbase_mm": "forward wheel-centre displacement"}
_LOAD_UNITS = {"Fx_wc_N": "N", "Fy_wc_N": "N", "Fz_wc_N": "N", "Mx_wc_Nm": "N.m", "My_wc_Nm": "N.m", "Mz_wc_Nm": "N.m"}
_UNITS = ('<UnitDefinitions>\n'
          '    <Unit name="mm"><BaseUnit m="1" factor="0.001"/></Unit>\n'
          '    <Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/></Unit>\n'
          '    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>\n'
          '    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>\n'
          '    <Unit name="1"/>\n'
          '  </UnitDefinitions>')


def model_identifier(name: str) -> str:
    """A C identifier from a model name (the binary's and the FMU's name)."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name or "kc") or "kc"
    return ("kc_" + ident) if not ident[0].isalpha() else ident


def variables(maps: Maps) -> list:
    """``[(value reference, name, causality, unit, description)]`` in value-reference order: the
    axes, the loads, the outputs (the order of kc_fmu.c)."""
    out = []
    for a in maps.axes:
        text = "rack travel along the rack axis" if a.name == "rack_mm" else \
            "vertical contact-patch travel held by the wheel pad (displacement control)"
        out.append((len(out), a.name, "input", "mm", f"{text}; grid {a.values[0]:g} .. {a.values[-1]:g} mm, "
                                                    f"{a.size} nodes, clamped outside"))
    for p in maps.prefixes:
        for ld in LOADS:
            out.append((len(out), p + ld, "input", _LOAD_UNITS[ld],
                        f"{ld[:2]} at the wheel centre, vehicle-frame direction"))
    for p in maps.prefixes:
        for o in OUTPUTS:
            out.append((len(out), p + o, "output", _OUTPUT_UNITS[o], _OUTPUT_TEXT[o]))
    return out


EQUATION_VARIABLES = (
    ("use_model_equations", "Boolean", "parameter", "fixed",
     "solve the model's own equations at every step (true, the default of export-fmu --model), or "
     "interpolate the maps (false: a bounded step cost)"),
    ("solve_status", "Integer", "output", "discrete",
     "1: the model's equations solved the step; 0: the maps answered (use_model_equations false); "
     "-1: the equations did not converge and the maps answered"),
    ("solve_iterations", "Integer", "output", "discrete", "Newton iterations of the last solve (0 with the maps)"))
"""The FMU's variables beside the Real ones when it holds the model's equations (kc_solve.h):
``(name, type, causality, variability, description)``, value references 0, 0, 1 (per type)."""


def model_description(maps: Maps, ident: str, guid: str, equations: bool = False,
                      equations_start: bool = True) -> str:
    vs = variables(maps)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(maps.model_name or ident)} guid="{guid}"',
             f'  description={quoteattr("K&C maps of " + (maps.model_file or maps.model_name))}',
             f'  generationTool="virtual_kc {__version__}" variableNamingConvention="flat" numberOfEventIndicators="0">',
             f'  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="true"'
             ' canInterpolateInputs="false" canBeInstantiatedOnlyOncePerProcess="false"'
             ' canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false">',
             '    <SourceFiles><File name="kc_fmu.c"/></SourceFiles>',
             '  </CoSimulation>',
             '  ' + _UNITS,
             '  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.001"/>',
             '  <ModelVariables>']
    for vr, name, causality, unit, text in vs:
        u = "" if unit == "1" else f' unit="{unit}"'
        start = ' start="0"' if causality == "input" else ""
        lines.append(f'    <ScalarVariable name={quoteattr(name)} valueReference="{vr}" causality="{causality}"'
                     f' variability="continuous" description={quoteattr(text)}><Real{u}{start}/></ScalarVariable>')
    out_index = [vr + 1 for vr, _, c, _, _ in vs if c == "output"]
    if equations:  # the parameter and the solve's Integer outputs (ModelVariables index = position)
        counts = {"Boolean": 0, "Integer": 0}
        for name, typ, causality, variability, text in EQUATION_VARIABLES:
            vr = counts[typ]
            counts[typ] += 1
            start = f' start="{str(bool(equations_start)).lower()}"' if causality == "parameter" else ""
            lines.append(f'    <ScalarVariable name={quoteattr(name)} valueReference="{vr}" causality="{causality}"'
                         f' variability="{variability}" description={quoteattr(text)}><{typ}{start}/></ScalarVariable>')
            if causality == "output":
                out_index.append(len(vs) + sum(counts.values()))
    lines.append('  </ModelVariables>')
    lines.append('  <ModelStructure>')
    n_in = sum(1 for v in vs if v[2] == "input")
    deps = " ".join(str(i + 1) for i in range(n_in))
    kinds = " ".join(["dependent"] * n_in)
    outs = [f'      <Unknown index="{i}" dependencies="{deps}" dependenciesKind="{kinds}"/>' for i in out_index]
    lines += ['    <Outputs>'] + outs + ['    </Outputs>', '    <InitialUnknowns>'] + outs + \
             ['    </InitialUnknowns>', '  </ModelStructure>', '</fmiModelDescription>', '']
    return "\n".join(lines)


def _c_double(v) -> str:
    """A double as a C literal: infinities (a curve's outer knots) as +-HUGE_VAL; NaN refused."""
    v = float(v)
    if v != v:
        raise ValueError("a NaN where the FMU's C source expects a number")
    return "HUGE_VAL" if v == float("inf") else "-HUGE_VAL" if v == float("-inf") else repr(v)


def c_array(name: str, ctype: str, values) -> str:
    """One C array constant, ``static const ctype name[n] = {...};`` (doubles written exactly, ints as
    ints; at least one element): how kc_data.h holds every table."""
    vals = [_c_double(v) if ctype == "double" else str(int(v)) for v in values]
    rows = [", ".join(vals[i:i + 6]) for i in range(0, len(vals), 6)]
    return f"static const {ctype} {name}[{max(len(vals), 1)}] = {{\n  " + ",\n  ".join(rows or ["0"]) + "\n};\n"


def data_header(maps: Maps, guid: str) -> str:
    """``kc_data.h``: the sizes, the axes and the node table (per node the outputs, then d output /
    d load row by row) as C constants; with load tables (:mod:`.load_tables`) their grid, the
    channels' levels (N, N*m), every wheel's B^-1 and the load-node table, on an axle B and the
    coupling tables; the axes' spline derivative matrices (:mod:`.hermite`)."""
    from .load_tables import inverse
    nw = len(maps.wheels)
    no = len(OUTPUTS)
    sizes = [a.size for a in maps.axes]
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
    n_nodes = int(np.prod(sizes))
    table = np.concatenate([maps.values, maps.slopes.reshape(n_nodes, -1)], axis=1)
    lt = maps.loads
    parts = [f"/* generated by virtual_kc {__version__} from the K&C maps of {maps.model_name} (docs/fmu.md) */\n",
             "#ifndef KC_DATA_H\n#define KC_DATA_H\n",
             f'#define KC_GUID "{guid}"\n',
             f"#define KC_N_AXES {len(maps.axes)}\n#define KC_N_WHEELS {nw}\n",
             f"#define KC_N_LOADS {6 * nw}\n#define KC_OUTPUTS_PER_WHEEL {no}\n#define KC_N_OUTPUTS {no * nw}\n",
             f"#define KC_QUAT_OFFSET {OUTPUTS.index('q_x')}\n#define KC_N_NODES {n_nodes}\n",
             f"#define KC_N_LEVELS {0 if lt is None else len(lt.fractions)}\n",
             c_array("KC_AXIS_SIZE", "int", sizes), c_array("KC_AXIS_OFFSET", "int", offsets),
             c_array("KC_AXIS_VALUES", "double", np.concatenate([a.values for a in maps.axes])),
             f"#define KC_HAS_RACK {int(len(maps.axes) > nw)}\n",
             *_splines("KC_SPLINE", maps.axes),
             c_array("KC_INPUT_START", "double", np.zeros(len(maps.axes) + 6 * nw)),
             *_derived_outputs(maps),
             _node_bytes(table.ravel())]
    if lt is not None:
        ls = [a.size for a in lt.axes]
        parts += [c_array("KC_LOAD_AXIS_SIZE", "int", ls),
                  c_array("KC_LOAD_AXIS_OFFSET", "int", np.concatenate([[0], np.cumsum(ls)[:-1]]).astype(int)),
                  c_array("KC_LOAD_AXIS_VALUES", "double", np.concatenate([a.values for a in lt.axes])),
                  f"#define KC_N_LOAD_NODES {int(np.prod(ls))}\n", *_splines("KC_LOAD_SPLINE", lt.axes),
                  c_array("KC_LEVELS", "double", lt.levels().ravel()),
                  c_array("KC_BINV", "double", np.concatenate([inverse(B).ravel() for B in lt.patterns])),
                  _node_bytes(lt.table.ravel(), "KC_LOAD_NODES")]
    crossed = lt is not None and lt.cross is not None
    parts.append(f"#define KC_CROSS {int(crossed)}\n")
    if crossed:  # per load node, wheel, channel i, level: [values, derivatives] x the other channels x stored outputs
        from .load_tables import OUTPUT_WEIGHTS
        codes, scales = lt.cross_codes
        both = np.stack([cross_stored(codes[..., 0]), cross_stored(codes[..., 1])], axis=2)  # (n, W, 2, S, 6, 5, K)
        parts += [_int16_bytes(np.transpose(both, (0, 1, 4, 6, 2, 5, 3)).ravel(), "KC_CROSS_CODES"),
                  _node_bytes(scales.ravel(), "KC_CROSS_SCALE"),
                  c_array("KC_AMPLITUDES", "double", lt.amplitudes),
                  c_array("KC_CROSS_UNIT", "double", [1.0 / OUTPUT_WEIGHTS[OUTPUTS.index(o)] for o in STORED_OUTPUTS])]
    coupled = lt is not None and lt.coupling is not None and nw > 1
    parts.append(f"#define KC_COUPLING {int(coupled)}\n#define KC_N_OTHERS {max(nw - 1, 1)}\n")
    if coupled:  # the axle's coupling (load_tables.py): B by rows, the coupling and the factor tables
        parts += [c_array("KC_B", "double", np.concatenate([np.asarray(B).ravel() for B in lt.patterns])),
                  _node_bytes(lt.coupling.ravel(), "KC_COUPLING_NODES"), _node_bytes(lt.psi.ravel(), "KC_PSI_NODES")]
    return "".join(parts + ["#endif\n"])


def _derived_outputs(maps: Maps) -> list:
    """The C constants of the outputs that follow from the stored ones (:data:`.maps.DERIVED_OUTPUTS`):
    per derived output its source (a centre coordinate), and per wheel the scale (+-1: the side
    sign where the definition takes it) and the offset (the design position), checked on the node
    table, the slopes and the load tables to 1e-9."""
    nw, no = len(maps.wheels), len(OUTPUTS)
    derived = list(DERIVED_OUTPUTS)
    signs = side_signs(maps.sides)
    scale, offset = np.zeros((nw, len(derived))), np.zeros((nw, len(derived)))
    tables = [maps.values.reshape(-1, nw, no), np.moveaxis(maps.slopes.reshape(len(maps.values), nw, no, -1), 2, -1)]
    if maps.loads is not None:
        tables.append(np.moveaxis(maps.loads.table, 2, -1))
    for d, name in enumerate(derived):
        src, sided = DERIVED_OUTPUTS[name]
        j, c = OUTPUTS.index(name), OUTPUTS.index(src)
        for k in range(nw):
            sg = signs[k] if sided else 1.0
            off = maps.values[0, k * no + j] - sg * maps.values[0, k * no + c]
            if not all(np.allclose(_take(t, k, j), sg * _take(t, k, c) + (off if i == 0 else 0.0), rtol=0, atol=1e-9)
                       for i, t in enumerate(tables)):
                raise ValueError(f"the FMU's output {name} of wheel {maps.wheels[k]} does not follow from the wheel "
                                 f"centre (expected {name} = {'side sign x ' if sided else ''}{src} - design)")
            scale[k, d], offset[k, d] = sg, off
    return [f"#define KC_STORED_PER_WHEEL {len(STORED_OUTPUTS)}\n#define KC_N_DERIVED {len(derived)}\n",
            c_array("KC_STORED", "int", [OUTPUTS.index(o) for o in STORED_OUTPUTS]),
            c_array("KC_DERIVED_OUT", "int", [OUTPUTS.index(o) for o in derived]),
            c_array("KC_DERIVED_SRC", "int", [STORED_OUTPUTS.index(DERIVED_OUTPUTS[o][0]) for o in derived]),
            c_array("KC_DERIVED_SCALE", "double", scale.ravel()), c_array("KC_DERIVED_OFFSET", "double", offset.ravel())]


def _take(t, k, j):
    """Output ``j`` of wheel ``k`` of a table whose second axis is the wheel and last the output."""
    return t[:, k, ..., j]


def _splines(name: str, axes) -> list:
    """Every axis's not-a-knot spline derivative matrix (:func:`.hermite.spline_operator`), row by
    row, concatenated, and their offsets: what kc_fmu.c differentiates the tables with."""
    from .hermite import spline_operator
    ops = [spline_operator(a.values).ravel() for a in axes]
    return [c_array(name, "double", np.concatenate(ops)),
            c_array(name + "_OFFSET", "int", np.concatenate([[0], np.cumsum([len(o) for o in ops])[:-1]]).astype(int))]


def _node_bytes(values, name: str = "KC_NODES") -> str:
    """A table as the bytes of little-endian IEEE doubles in a string literal (octal escapes,
    three digits each): the compiler reads it in about a second where a megabyte of decimal
    literals takes it a quarter of a minute. ``<name>_FIRST`` lets the FMU check, at
    instantiation, that the host reads the bytes back as the same doubles."""
    data = np.ascontiguousarray(values, dtype="<f8")
    return _bytes_literal(data.tobytes(), name, "double", repr(float(data[0])),
                          "little-endian IEEE 754 doubles (the x86-64 and AArch64 layout)")


def _int16_bytes(values, name: str) -> str:
    """A table of whole numbers in +-32767 as the bytes of little-endian 16-bit integers (as
    :func:`_node_bytes`)."""
    v = np.asarray(values, np.float64)
    if not (np.all(v == np.rint(v)) and np.all(np.abs(v) <= 32767)):
        raise ValueError(f"{name}: the codes are not 16-bit whole numbers")
    return _bytes_literal(np.ascontiguousarray(v.astype("<i2")).tobytes(), name, "short", str(int(v.ravel()[0])),
                          "little-endian 16-bit integers")


def _bytes_literal(raw: bytes, name: str, ctype: str, first: str, layout: str) -> str:
    """``raw`` as a C string literal ``<name>_BYTES`` (octal escapes), read as ``ctype`` through
    ``<name>``, with ``<name>_FIRST`` (``first``: the first element as C reads it back)."""
    octal = [f"\\{c:03o}" for c in range(256)]
    esc = ["".join(map(octal.__getitem__, raw[i:i + 64])) for i in range(0, len(raw), 64)]
    return (f"#define {name}_FIRST {first}\n"
            f"/* {layout} */\n"
            f"static const char {name}_BYTES[{len(raw) + 1}] __attribute__((aligned(8))) =\n"
            + "\n".join(f'  "{e}"' for e in esc) + ";\n"
            f"#define {name} ((const {ctype} *)(const void *)({name}_BYTES))\n")


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise RuntimeError("export-fmu needs a C compiler to build the FMU's binary: found none "
                           "(no $CC, cc or gcc on PATH); expected gcc or another C compiler")
    return cc


def build_fmu(maps: Maps, out_path, *, identifier: str | None = None, model=None,
              equations_start: bool = True) -> Path:
    """Write the FMU of ``maps`` to ``out_path`` (a ``.fmu`` zip). Returns its path. With ``model``
    (the model the maps tabulate) the FMU also holds the model's equations and solves them at every
    step (:mod:`.equations`, kc_solve.h), the maps its fallback; its parameter
    ``use_model_equations`` starts ``equations_start`` (false: the maps answer until the importer
    sets it). Raises RuntimeError with the compiler's message when the binary cannot be built,
    ValueError when the model's equations cannot go into an FMU."""
    out = Path(out_path)
    ident = identifier or model_identifier(maps.model_name)
    equations = ""
    if model is not None:
        from .equations import equations_header
        equations = equations_header(model, maps.axes, c_array)
        # the parameter's start value, for kc_fmu.c (its modelDescription.xml says the same)
        equations += f"#define KC_EQUATIONS_START {int(bool(equations_start))}\n"
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"virtual_kc/{maps.digest}/{ident}/{maps.shape}"
                                                     f"/{int(bool(equations))}"
                                                     f"{'' if not equations or equations_start else '/maps'}")) + "}"
    with tempfile.TemporaryDirectory(prefix="kc_fmu_") as tmp:
        t = Path(tmp)
        src = t / "sources"
        binp = t / "binaries" / PLATFORM
        src.mkdir(parents=True)
        binp.mkdir(parents=True)
        shutil.copyfile(TEMPLATE, src / "kc_fmu.c")
        shutil.copyfile(SOLVER, src / "kc_solve.h")
        header = data_header(maps, guid)
        if equations:
            header = header[:header.rindex("#endif")] + equations + "#endif\n"
        (src / "kc_data.h").write_text(header)
        (t / "modelDescription.xml").write_text(model_description(maps, ident, guid, bool(equations),
                                                                  equations_start))
        so = binp / f"{ident}.so"
        cmd = [compiler(), "-shared", "-fPIC", "-O3", "-std=c99", "-fno-strict-aliasing", "-fvisibility=hidden", "-o", str(so),
               str(src / "kc_fmu.c"), "-lm"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        if p.returncode != 0:
            raise RuntimeError(f"export-fmu: compiling the FMU's binary failed ({' '.join(cmd[:1])}): "
                               f"{p.stderr.strip()[-2000:]}")
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp_zip = out.with_name(out.name + ".part")
        try:  # the FMU whole or not at all, also when interrupted
            with zipfile.ZipFile(tmp_zip, "w", zipfile.ZIP_DEFLATED) as z:
                for f in ("modelDescription.xml", "sources/kc_fmu.c", "sources/kc_data.h", "sources/kc_solve.h",
                          f"binaries/{PLATFORM}/{ident}.so"):
                    z.write(t / f, f)
            os.replace(tmp_zip, out)
        except BaseException:
            tmp_zip.unlink(missing_ok=True)
            raise
    return out
