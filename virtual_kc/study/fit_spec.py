"""The fit file (`virtual-kc fit`, docs/correlation.md): its schema and validation into a :class:`FitProblem` (the model, the parameters and their bounds, the measured tests, the objective), and the noise estimate of a measured channel."""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
import numpy as np
from ..errors import ConfigError, VirtualKCError
from ..model.yamlio import Field, document_line, parse_yaml_text


TOP_KEYS = ("name", "description", "model", "tests", "parameters", "objective", "multistart", "seed",
            "max_iterations", "gradient_noise_pct")


TEST_KEYS = ("file", "map", "channels", "noise", "samples", "name")


OBJECTIVES = ("channels", "gradients", "both")


DEFAULT_CHANNELS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")


IDENTIFIABLE_CORRELATION = 0.95


LOADED_NOISE_FRACTION = 0.1
"""A parameter is loaded by the tests when moving it over its whole range changes the weighted
residual vector by more than this (in noise units): else it is held at nominal and flagged."""


PIN_SEQUENCES = ("bounce", "lateral", "longitudinal_braking", "longitudinal_traction", "aligning_torque", "steer")
"""The bundled tests a fit may recommend to pin a parameter it could not identify."""


class FitOutputError(VirtualKCError):
    """The fit folder is not usable (exists without --resume or --force)."""


@dataclass(frozen=True, eq=False)
class FitTest:
    """One measured test of a fit: the test, its sequence, the channels fitted and their noise."""

    name: str
    measured: object  # virtual_kc.measurement.MeasuredTest
    sequence: object  # its Sequence
    channels: tuple  # channel names (with wheel prefix on an axle)
    noise: dict  # channel -> 1-sigma noise (config units)
    noise_given: dict  # channel -> True when the fit file gave it
    gradient_specs: tuple  # resolved gradients (objective gradients or both)
    gradient_values: dict  # key -> measured value


@dataclass(frozen=True, eq=False)
class FitProblem:
    """A parsed, checked fit file (also what :class:`~.evaluate.VariantBuilder` needs:
    ``model``, ``factors``, ``rod_parts``)."""

    name: str
    description: str
    file: str
    text: str
    model: object
    factors: tuple
    rod_parts: dict
    tests: tuple
    objective: str
    multistart: int
    seed: int
    max_iterations: int
    gradient_noise_pct: float
    model_sources: dict = field(default_factory=dict)

    @property
    def lower(self) -> np.ndarray:
        return np.array([f.low for f in self.factors])

    @property
    def upper(self) -> np.ndarray:
        return np.array([f.high for f in self.factors])

    @property
    def nominal(self) -> np.ndarray:
        return np.array([f.nominal for f in self.factors])

    def to_source(self) -> "FitSource":
        return FitSource(self.text, self.file, dict(self.model_sources), self.model.file,
                         tuple(t.measured for t in self.tests))


@dataclass(frozen=True)
class FitSource:
    """Everything a worker needs to rebuild the same :class:`FitProblem`, as plain data."""

    text: str
    file: str
    model_sources: dict
    model_file: str
    measured: tuple

    @cached_property
    def digest(self) -> str:
        """A hash of the fit's texts and measured data (computed once per source)."""
        h = hashlib.sha256(self.text.encode())
        for k in sorted(self.model_sources):
            h.update(k.encode() + self.model_sources[k].encode())
        for mt in self.measured:
            for d in (mt.inputs, mt.channels):
                for k in sorted(d):
                    h.update(k.encode() + np.ascontiguousarray(d[k]).tobytes())
        return h.hexdigest()


# ------------------------------------------------------------------------------------------------
# the fit file
# ------------------------------------------------------------------------------------------------
def load_fit(path) -> FitProblem:
    """Read and check a fit file (module docstring; docs/correlation.md)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(p), None, "<file>", "no such fit file", "a fit YAML file (docs/correlation.md)")
    return fit_from_text(p.read_text(encoding="utf-8"), str(p))


def fit_from_text(text: str, file: str = "<text>", *, model=None, measured=None) -> FitProblem:
    """Parse a fit. ``model`` and ``measured`` (the tests, in order) skip reading those files
    (a worker rebuilding the problem from a :class:`FitSource`)."""
    from ..measurement import load_measured
    from ..model.loading import load_model
    from .spec import parse_factors
    data = parse_yaml_text(text, file)
    root = Field(data, file, document_line(data, text), "")
    root.mapping("a fit: a mapping with the fields " + ", ".join(TOP_KEYS))
    root.check_keys(TOP_KEYS, ("name", "model", "tests", "parameters"))
    name = root.get("name").text("a fit name")
    if not all(c.isalnum() or c in "-_." for c in name):
        raise root.get("name").error(f"the name {name!r}", "letters, digits, - _ . only (it names the fit folder)")
    here = Path(file).parent
    mf = root.get("model")
    if model is None:
        mname = mf.text("a model file path or a bundled model name")
        from ..resources import resolve_resource
        try:
            mp = resolve_resource(str(here / mname) if (here / mname).exists() else mname, "config")
        except (FileNotFoundError, ValueError):
            raise mf.error(f"the model file {mname!r}, which does not exist",
                           "a model file path (relative to the fit file) or a bundled model name") from None
        model = load_model(mp)
    objective = root.get("objective", "channels").text("channels, gradients or both", choices=OBJECTIVES)
    gpct = root.get("gradient_noise_pct", 2.0).number("a positive percentage", positive=True, max_abs=100)
    tests = []
    tf = root.get("tests").list("a non-empty list of measured tests {file, map, channels, noise}", min_len=1)
    for i, t in enumerate(tf):
        t.mapping("a measured test: {file, map, channels, noise}")
        t.check_keys(TEST_KEYS, ("file",))
        if measured is not None:
            mt = measured[i]
        else:
            ff = t.get("file")
            mfile = here / ff.text("a measured test file (relative to the fit file)")
            mapf = here / t.get("map").text("a channel map file") if t.has("map") else None
            mt = load_measured(mfile, mapf)
        if t.has("samples"):
            sf = t.get("samples")
            a, b = sf.vector(2, "[first, last] sample numbers (from 1)")
            if not (1 <= a < b <= mt.n_samples) or a != int(a) or b != int(b):
                raise sf.error(f"the samples [{a:g}, {b:g}]", f"whole sample numbers within 1..{mt.n_samples}")
            mt = mt.window(int(a) - 1, int(b))
        tname = t.get("name", Path(mt.file).stem).text("a test name")
        if t.has("channels"):
            chans = []
            for c in t.get("channels").list("a list of channels to fit", min_len=1):
                cn = c.text("a channel name")
                if cn not in mt.channels:
                    names = [k for k in mt.channels if k.endswith("." + cn)]
                    if not names:
                        import difflib
                        hint = difflib.get_close_matches(cn, list(mt.channels), n=1)
                        raise c.error(f"the channel {cn!r}, which the test {tname!r} does not carry",
                                      "one of " + ", ".join(mt.channels) + (f" (did you mean {hint[0]!r}?)" if hint else ""))
                    chans.extend(names)
                else:
                    chans.append(cn)
        else:
            chans = [k for k in mt.channels if k.split(".")[-1] in DEFAULT_CHANNELS]
        if objective != "gradients" and not chans:
            raise t.error("a test with none of the wheel channels", "channels to fit (channels: [...])")
        given = {}
        if t.has("noise"):
            for k, v in t.get("noise").mapping("a mapping of channel (or unit: mm, deg, N) to noise (1 sigma)").items():
                given[str(k)] = v.number("a positive noise level", positive=True, max_abs=1e6)
        noise, noise_given = {}, {}
        for c in chans:
            base = c.split(".")[-1]
            unit = base.rsplit("_", 1)[-1]
            hit = next((given[k] for k in (c, base, unit) if k in given), None)
            if hit is not None:
                noise[c] = hit
                noise_given[c] = True
            else:
                noise[c] = estimate_noise(mt.channels[c], mt.inputs[mt.driving_input])
                noise_given[c] = False
        specs, gvals = (), {}
        if objective != "channels":
            g = mt.gradients()
            specs = tuple(s for s in mt.gradient_specs() if g.get(s["key"], {}).get("value") is not None)
            gvals = {s["key"]: g[s["key"]]["value"] for s in specs}
            if not specs:
                raise t.error(f"a test with no gradient its samples give ({', '.join(g) or 'none'})",
                              "a test whose driving input spans a gradient's window, or objective: channels")
        tests.append(FitTest(tname, mt, mt.sequence(), tuple(chans), noise, noise_given, specs, gvals))
    factors, rod_parts = parse_factors(root.get("parameters"), model)
    multistart = root.get("multistart", 0).integer("a whole number of extra starts (0 or more)", minimum=0)
    seed = root.get("seed", 0).integer("a whole number", minimum=0)
    max_it = root.get("max_iterations", 50).integer("a whole number of iterations (1 or more)", minimum=1)
    desc = root.get("description", "").value or ""
    try:
        sources = model.portable_sources()
    except Exception:  # noqa: BLE001 - a model built in code has no portable source
        sources = {}
    return FitProblem(name, str(desc).strip(), file, text, model, factors, rod_parts, tuple(tests), objective,
                      multistart, seed, max_it, gpct, sources)


def fit_from_source(src: FitSource) -> FitProblem:
    from ..model.loading import model_from_text
    corners = {k[len("corners/"):]: v for k, v in src.model_sources.items() if k.startswith("corners/")}
    model = model_from_text(src.model_sources["model.yaml"], src.model_file, corners or None)
    return fit_from_text(src.text, src.file, model=model, measured=list(src.measured))


def estimate_noise(y, x=None) -> float:
    """The white-noise level (1 sigma) of a sampled channel ``y`` against the driving input ``x``:
    on each branch where ``x`` moves one way (loading, unloading), every inner sample's departure
    from the straight line through its two neighbours, ``e = y_k - (w y_{k-1} + (1 - w) y_{k+1})``,
    whose variance is ``sigma^2 (1 + w^2 + (1 - w)^2)`` for white noise on a curve that is locally
    straight. Without ``x``, the same along the sample order. Floored at 1e-9 of the range."""
    y = np.asarray(y, float)
    x = np.arange(len(y), dtype=float) if x is None else np.asarray(x, float)
    floor = max(1e-9 * float(np.ptp(y)), 1e-12)
    terms = []
    k = 0
    n = len(y)
    while k < n - 2:
        d = np.sign(x[k + 1] - x[k])
        j = k + 1
        while j + 1 < n and d != 0 and np.sign(x[j + 1] - x[j]) == d:
            j += 1
        for i in range(k + 1, j):  # a branch k..j with x strictly monotone
            span = x[i + 1] - x[i - 1]
            w = (x[i + 1] - x[i]) / span
            e = y[i] - (w * y[i - 1] + (1.0 - w) * y[i + 1])
            terms.append(e * e / (1.0 + w * w + (1.0 - w) ** 2))
        k = j + 1  # the next branch starts after the reversal (a loop may jump there: friction)
    if len(terms) < 3:
        return floor
    return max(math.sqrt(float(np.mean(terms))), floor)
