"""Find bundled model files, test sequences and studies by bare name.

``resolve_resource("lateral.yaml", "test_sequences")`` works the same from a source checkout,
a venv (``make venv``) and a colcon install (``ros2 run virtual_kc rig --sequence lateral``).

Rules:

* A name with a directory part (``./x.yaml``, ``cfg/x.yaml``, ``/abs/x.yaml``, ``~/x.yaml``) or a
  name that is an existing file is used as is; it is never searched for elsewhere.
* A bare file name is looked up, first match wins, in

  1. the working directory;
  2. the installed share directory,
     ``ament_index_python.get_package_share_directory("virtual_kc")/<kind>/`` (kind: ``config``,
     ``test_sequences`` or ``studies``)
     (skipped when ament_index_python is missing or the package is not in the ament index);
  3. the source tree, ``<repo>/<kind>/`` (only when this module runs from a checkout, i.e.
     ``<repo>/package.xml`` exists).

* A name that does not end in ``.yaml`` is also tried with ``.yaml`` appended (in each place,
  right after the name itself).

Every path returned is absolute. Nothing found raises :class:`ResourceNotFoundError`
(a :class:`FileNotFoundError`) whose message lists the bundled names and the places searched.
"""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

PACKAGE = "virtual_kc"
KINDS = ("config", "test_sequences", "studies")
SUFFIX = ".yaml"

__all__ = ["KINDS", "ResourceNotFoundError", "bundled_names", "resolve_resource", "search_dirs"]


class ResourceNotFoundError(FileNotFoundError):
    """A model file or test sequence could not be found.

    Attributes: ``name`` (as given), ``kind``, ``searched`` (list of Paths tried, in order) and
    ``bundled`` (sorted bundled names of that kind).
    """

    def __init__(self, name: str, kind: str, searched: List[Path], bundled: List[str]):
        self.name = name
        self.kind = kind
        self.searched = list(searched)
        self.bundled = list(bundled)
        what = {"config": "model file", "test_sequences": "test sequence", "studies": "study file"}[kind]
        lines = [f"{what} {name!r} not found."]
        lines.append("bundled %s: %s" % (kind, ", ".join(self.bundled) if self.bundled else "(none)"))
        lines.append("searched:")
        lines.extend(f"  {p}" for p in self.searched)
        super().__init__("\n".join(lines))

    def __str__(self) -> str:  # OSError would otherwise print the args tuple for several args
        return self.args[0]


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}; got {kind!r}")


def _ament_share_directory() -> Optional[Path]:
    """The installed share directory of the package, or None when there is none."""
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE))
    except (LookupError, OSError, ValueError):
        # PackageNotFoundError is a KeyError; OSError when AMENT_PREFIX_PATH is unset or empty.
        return None


def _source_root() -> Optional[Path]:
    """The repository root when running from a checkout (or an editable install), else None."""
    root = Path(__file__).resolve().parents[1]
    return root if (root / "package.xml").is_file() else None


def _package_dirs(kind: str) -> List[Path]:
    """Installed and source directories of ``kind``, in search order, without duplicates."""
    dirs: List[Path] = []
    share = _ament_share_directory()
    if share is not None:
        dirs.append(share / kind)
    root = _source_root()
    if root is not None:
        dirs.append(root / kind)
    unique: List[Path] = []
    seen = set()
    for d in dirs:
        key = d.resolve() if d.exists() else d
        if key not in seen:
            seen.add(key)
            unique.append(d)
    return unique


def search_dirs(kind: str) -> List[Path]:
    """Directories searched for a bare name of ``kind``, in order (they need not exist)."""
    _check_kind(kind)
    return [Path.cwd()] + _package_dirs(kind)


def bundled_names(kind: str) -> List[str]:
    """Sorted names of the ``*.yaml`` files shipped with the package (installed and source).

    The working directory is searched by :func:`resolve_resource` but is not "bundled", so its
    files are not listed here.
    """
    _check_kind(kind)
    names = set()
    for d in _package_dirs(kind):
        if d.is_dir():
            names.update(p.name for p in d.glob("*" + SUFFIX) if p.is_file())
    return sorted(names)


def _candidates(name: str) -> List[str]:
    return [name] if name.endswith(SUFFIX) else [name, name + SUFFIX]


def resolve_resource(name_or_path: str, kind: str) -> Path:
    """Return the absolute path of the file ``name_or_path`` of ``kind`` (see module docstring)."""
    _check_kind(kind)
    text = str(name_or_path)
    if not text.strip():
        raise ValueError(f"empty {kind} name")
    given = Path(text).expanduser()

    if given.is_file():
        return given.absolute()

    has_dir = given.is_absolute() or given.parent != Path(".") or text.startswith("~")
    if has_dir:
        tried = [Path(c).expanduser() for c in _candidates(text)]
        for p in tried:
            if p.is_file():
                return p.absolute()
        raise ResourceNotFoundError(text, kind, [p.absolute() for p in tried], bundled_names(kind))

    tried = []
    for d in search_dirs(kind):
        for c in _candidates(text):
            p = d / c
            tried.append(p)
            if p.is_file():
                return p.absolute()
    raise ResourceNotFoundError(text, kind, tried, bundled_names(kind))
