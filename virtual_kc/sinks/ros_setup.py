"""The run's setup message: the model and sequence files (their text, with the axle's corner files) that every recording and the /setup topic carry, so a run can be rebuilt from its recording alone."""
from __future__ import annotations

from typing import Any, Mapping
from .ros_topics import FRAME_ID


def text_of(obj: Any) -> str | None:
    """The YAML text of a model or sequence object (or of a path / str given as such)."""
    if obj is None:
        return None
    if isinstance(obj, str):
        return obj
    for attr in ("source_text", "resolved_yaml", "text", "yaml_text"):
        v = getattr(obj, attr, None)
        if isinstance(v, str) and v:
            return v
    for meth in ("to_yaml", "dump_yaml", "as_yaml"):
        f = getattr(obj, meth, None)
        if callable(f):
            return f()
    return None


def model_files_of(model: Any) -> dict:
    """``{name: text}`` of a model: ``model.yaml`` and, for an axle, its corner files
    (``corners/<file>``, which that ``model.yaml`` points to; virtual_kc.model.sources), so that a
    recording alone makes the model again; ``model.yaml`` alone for anything else."""
    portable = getattr(model, "portable_sources", None)
    if callable(portable):
        return dict(portable())
    return {"model.yaml": text_of(model) or ""}


def file_of(obj: Any) -> str:
    for attr in ("file", "path", "source_file"):
        v = getattr(obj, attr, None)
        if v:
            return str(v)
    return ""


_SETUP_TEXTS: dict = {}  # the last few setup texts by key (a study sends the same ones again)


def setup_text(model: Any, sequence: Any, extra: Mapping | None = None) -> str:
    """The ``setup`` YAML: version, frame, units and the resolved model and sequence YAML."""
    import yaml

    from virtual_kc import __version__

    data = {"virtual_kc": __version__, "frame_id": FRAME_ID,
            "units": "SI (m, rad, N, N*m), REP-103",
            "model_file": file_of(model), "sequence_file": file_of(sequence)}
    data.update(dict(extra or {}))
    files = model_files_of(model)
    data["model_yaml"] = files.pop("model.yaml")
    if files:  # an axle: the corner files its model_yaml points to (corners/<file>)
        data["model_corners"] = files
    data["sequence_yaml"] = text_of(sequence) or ""
    try:  # the rig and the recorder of one run ask for the same text: dump it once
        key = tuple(data.items())
        hash(key)
    except TypeError:
        key = None
    text = _SETUP_TEXTS.get(key) if key is not None else None
    if text is not None:
        return text

    class _Dumper(yaml.SafeDumper):
        pass

    def _str(dumper, value):  # multi-line texts as literal blocks, readable in `ros2 topic echo`
        style = "|" if "\n" in value and not value[:1].isspace() else None
        return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)

    _Dumper.add_representer(str, _str)
    text = yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=100000)
    if key is not None:
        if len(_SETUP_TEXTS) >= 8:
            _SETUP_TEXTS.clear()
        _SETUP_TEXTS[key] = text
    return text


def setup_message(text: str):
    from std_msgs.msg import String

    return String(data=text)



