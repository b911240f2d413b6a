"""A model's files as a self-contained set, for run folders and recordings.

A single-corner model is one file. An axle file names its corner files (``corners: {front_left:
{file: double_wishbone.yaml}}``), resolved relative to the axle file or as bundled names. A copy
of the axle file alone (a run folder's ``model.yaml``, a recording's attachment) would then not
load elsewhere, or, worse, would load a different file of the same name (a bundled corner in
place of the user's own). :func:`portable_sources` gives the set that always makes the same
model again: ``model.yaml`` with each corner's ``file:`` pointing to ``corners/<file>``, and
those corner files as they were read.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import PurePosixPath

MODEL_FILE = "model.yaml"
CORNERS_DIR = "corners"


@dataclass(frozen=True)
class CornerSource:
    """One ``corners:`` entry of an axle file as read: the wheel, the YAML line of its ``file:``
    field, the value written there, the file it resolved to and that file's text."""

    wheel: str
    file_line: int | None
    file_value: str
    path: str
    text: str


def portable_sources(model) -> dict:
    """``{name: text}``: ``model.yaml`` and, for an axle, ``corners/<file>`` per distinct corner
    file. Names are relative POSIX paths. Raises ValueError if the axle text cannot be pointed at
    the copies (a ``file:`` value not on its recorded line), rather than give a set that does
    not reload."""
    return {name: text for name, text, _ in portable_files(model)}


def portable_files(model) -> list:
    """:func:`portable_sources` as ``(name, text, the file it was read from)`` triples."""
    text = model.source_text or ""
    corners = tuple(getattr(model, "corner_sources", ()) or ())
    if not corners:
        return [(MODEL_FILE, text, model.file)]
    names = _copy_names(corners)
    lines = text.splitlines(keepends=True)
    done = set()
    for c in corners:
        key = (c.file_line, c.file_value)
        if key in done:
            continue
        done.add(key)
        i = (c.file_line or 0) - 1
        if not 0 <= i < len(lines):
            raise ValueError(f"{model.file}: corners.{c.wheel}.file: no line {c.file_line} to point at the copy")
        copy = names[c.file_value, c.text]
        new, n = _file_value_pattern(c.file_value).subn(lambda m: m.group(1) + copy, lines[i], count=1)
        if n == 1:
            lines[i] = new
            continue
        # the value alone on one of the next lines (``file:`` then the value, indented)
        for j in range(i + 1, min(i + 4, len(lines))):
            body = lines[j].strip()
            if body in (c.file_value, f"'{c.file_value}'", f'"{c.file_value}"'):
                lines[j] = lines[j].replace(body, copy, 1)
                break
        else:
            raise ValueError(f"{model.file}:{c.file_line}: corners.{c.wheel}.file: the value {c.file_value!r} "
                             "is not on its line as written; cannot point it at the copy")
    out = [(MODEL_FILE, "".join(lines), model.file)]
    seen = set()
    for c in corners:
        name = names[c.file_value, c.text]
        if name not in seen:
            seen.add(name)
            out.append((name, c.text, c.path))
    return out


def _file_value_pattern(value: str):
    """``file: <value>`` with the value plain, 'single' or "double" quoted."""
    v = re.escape(value)
    return re.compile(r"(\bfile\s*:\s*)(?:" + v + r"(?=\s*[,}#\n\r]|\s*$)|'" + v + r"'|\"" + v + r"\")")


def _copy_names(corners) -> dict:
    """(file value, text) -> ``corners/<name>``; one copy per distinct file, distinct names."""
    names = {}
    used = set()
    for c in corners:
        key = (c.file_value, c.text)
        if key in names:
            continue
        base = PurePosixPath(c.file_value.replace("\\", "/")).name or "corner.yaml"
        base = re.sub(r"[^A-Za-z0-9._-]", "_", base)
        if not base.endswith((".yaml", ".yml")):
            base += ".yaml"
        name = f"{CORNERS_DIR}/{base}"
        k = 2
        while name in used:
            stem, dot, ext = base.rpartition(".")
            name = f"{CORNERS_DIR}/{stem}_{k}{dot}{ext}"
            k += 1
        used.add(name)
        names[key] = name
    return names


_CORNER_NAME = re.compile(r"^" + CORNERS_DIR + r"/[A-Za-z0-9_-][A-Za-z0-9._-]*$")


def is_corner_name(name: str) -> bool:
    """True for a name :func:`portable_sources` gives a corner file (``corners/<file>``, one
    plain file name: safe to write below a folder)."""
    return bool(_CORNER_NAME.match(name)) and ".." not in name


def corner_texts(sources: dict) -> dict:
    """The corner files of a set from :func:`portable_sources` (or a recording's attachments),
    keyed as the portable ``model.yaml`` names them, for ``model_from_text(corner_texts=...)``."""
    return {n: t for n, t in sources.items() if is_corner_name(n)}


def rod_parts(model) -> dict:
    """``{rod: (axial characteristic without its stops, (stop curves))}`` from the model's YAML,
    so that a rate factor of a study or a sequence's ``rod_rate_scale`` scales the spring, not its
    stops. On an axle, the corners' rods come from the corner files
    as read (``model.corner_sources``), under their suffixed names (``spring_L``; a mirror image
    keeps a rod's axial characteristic), and the axle file's own rods from the axle file."""
    from .yamlio import Field, document_line, parse_yaml_text
    out = {}
    if not model.source_text:
        return out
    data = parse_yaml_text(model.source_text, model.file)
    root = Field(data, model.file, document_line(data, model.source_text), "")
    if isinstance(data, dict) and "corners" in data and model.corner_sources:
        texts = {c.wheel: c for c in model.corner_sources}
        for wn, cf in root.get("corners").items():
            c = texts.get(str(wn))
            if c is None or not isinstance(cf.value, dict):
                continue
            suffix = str(cf.value.get("suffix", "_" + str(wn)))
            cdata = parse_yaml_text(c.text, c.path)
            croot = Field(cdata, c.path, document_line(cdata, c.text), "")
            out.update({name + suffix: parts for name, parts in _rods_of(croot).items()})
    out.update(_rods_of(root))
    return out


def _rods_of(root) -> dict:
    from .curves import parse_curve, stop_curve
    out = {}
    if not root.has("spring_rods"):
        return out
    for rn, rf in root.get("spring_rods").items():
        base = parse_curve(rf.get("axial"), "N/mm")
        stops = []
        for key, kind in (("bump_stop", "bump"), ("rebound_stop", "rebound")):
            if rf.has(key):
                sf = rf.get(key)
                travel = sf.get("travel_mm").number() if sf.has("travel_mm") else None
                stops.append(stop_curve(parse_curve(sf.get("curve"), "N/mm"), sf.get("clearance_mm").number(), kind,
                                        travel))
        out[str(rn)] = (base, tuple(stops))
    return out
