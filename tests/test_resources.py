"""Bare-name lookup of model files and test sequences (virtual_kc/resources.py).

Every test builds its own fake "working directory", "installed share directory" and "source
tree" in tmp_path, so the result does not depend on the repo contents or on AMENT_PREFIX_PATH.
"""
from pathlib import Path

import pytest

from virtual_kc import resources
from virtual_kc.resources import ResourceNotFoundError, bundled_names, resolve_resource


@pytest.fixture
def places(tmp_path, monkeypatch):
    """cwd, share (as the ament index would report it) and source root, all empty."""
    cwd = tmp_path / "cwd"
    share = tmp_path / "install" / "share" / "virtual_kc"
    src = tmp_path / "src"
    for d in (cwd, share / "config", share / "test_sequences", src / "config", src / "test_sequences"):
        d.mkdir(parents=True)
    (src / "package.xml").write_text("<package/>")
    monkeypatch.chdir(cwd)

    import ament_index_python.packages as aip

    def fake_share(name):
        assert name == "virtual_kc"
        return str(share)

    monkeypatch.setattr(aip, "get_package_share_directory", fake_share)
    monkeypatch.setattr(resources, "_source_root", lambda: src)
    return {"cwd": cwd, "share": share, "src": src}


def _put(path: Path, text="x: 1\n") -> Path:
    path.write_text(text)
    return path


def test_cwd_wins_over_share_and_source(places):
    _put(places["cwd"] / "lateral.yaml")
    _put(places["share"] / "test_sequences" / "lateral.yaml")
    _put(places["src"] / "test_sequences" / "lateral.yaml")
    assert resolve_resource("lateral.yaml", "test_sequences") == places["cwd"] / "lateral.yaml"


def test_share_wins_over_source(places):
    _put(places["share"] / "test_sequences" / "lateral.yaml")
    _put(places["src"] / "test_sequences" / "lateral.yaml")
    got = resolve_resource("lateral.yaml", "test_sequences")
    assert got == places["share"] / "test_sequences" / "lateral.yaml"
    assert got.is_absolute()


def test_source_tree_is_last(places):
    _put(places["src"] / "config" / "car.yaml")
    assert resolve_resource("car.yaml", "config") == places["src"] / "config" / "car.yaml"


def test_kinds_are_separate(places):
    _put(places["src"] / "config" / "car.yaml")
    with pytest.raises(ResourceNotFoundError):
        resolve_resource("car.yaml", "test_sequences")


def test_yaml_suffix_is_optional(places):
    _put(places["share"] / "test_sequences" / "lateral.yaml")
    assert resolve_resource("lateral", "test_sequences") == places["share"] / "test_sequences" / "lateral.yaml"


def test_exact_name_before_suffixed_name_in_same_dir(places):
    _put(places["cwd"] / "lateral")
    _put(places["cwd"] / "lateral.yaml")
    assert resolve_resource("lateral", "test_sequences") == places["cwd"] / "lateral"


def test_suffix_does_not_beat_search_order(places):
    # cwd has lateral.yaml, share has a file literally called "lateral": the cwd still wins,
    # because each place is tried completely (name, then name.yaml) before the next one.
    _put(places["cwd"] / "lateral.yaml")
    _put(places["share"] / "test_sequences" / "lateral")
    assert resolve_resource("lateral", "test_sequences") == places["cwd"] / "lateral.yaml"


def test_path_with_directory_is_used_as_is(places, tmp_path):
    other = tmp_path / "elsewhere"
    other.mkdir()
    _put(other / "lateral.yaml")
    _put(places["share"] / "test_sequences" / "lateral.yaml")
    assert resolve_resource(str(other / "lateral.yaml"), "test_sequences") == other / "lateral.yaml"
    # relative with a directory part: relative to the cwd, never searched elsewhere
    sub = places["cwd"] / "mine"
    sub.mkdir()
    _put(sub / "lateral.yaml")
    assert resolve_resource("mine/lateral.yaml", "test_sequences") == sub / "lateral.yaml"
    assert resolve_resource("./mine/lateral", "test_sequences") == sub / "lateral.yaml"


def test_missing_path_with_directory_is_not_searched(places):
    _put(places["share"] / "test_sequences" / "lateral.yaml")
    with pytest.raises(ResourceNotFoundError) as ei:
        resolve_resource("nowhere/lateral.yaml", "test_sequences")
    assert ei.value.searched == [places["cwd"] / "nowhere" / "lateral.yaml"]


def test_not_found_message_lists_bundled_names_and_places(places):
    _put(places["share"] / "test_sequences" / "b_roll.yaml")
    _put(places["src"] / "test_sequences" / "a_lateral.yaml")
    _put(places["src"] / "test_sequences" / "b_roll.yaml")
    _put(places["src"] / "test_sequences" / "notes.txt")
    _put(places["cwd"] / "not_bundled.yaml")
    with pytest.raises(FileNotFoundError) as ei:
        resolve_resource("braking", "test_sequences")
    err = ei.value
    assert isinstance(err, ResourceNotFoundError)
    assert err.bundled == ["a_lateral.yaml", "b_roll.yaml"]
    msg = str(err)
    assert "'braking'" in msg
    assert "a_lateral.yaml, b_roll.yaml" in msg
    for d in (places["cwd"], places["share"] / "test_sequences", places["src"] / "test_sequences"):
        assert str(d / "braking.yaml") in msg
    # search order is reported in order
    assert msg.index(str(places["cwd"])) < msg.index(str(places["share"])) < msg.index(str(places["src"]))


def test_bundled_names(places):
    _put(places["share"] / "config" / "z.yaml")
    _put(places["src"] / "config" / "a.yaml")
    _put(places["src"] / "config" / "z.yaml")
    (places["src"] / "config" / "dir.yaml").mkdir()
    assert bundled_names("config") == ["a.yaml", "z.yaml"]
    assert bundled_names("test_sequences") == []


@pytest.mark.parametrize("failure", ["not_found", "no_env", "import_error"])
def test_ament_lookup_failures_are_tolerated(places, monkeypatch, failure):
    import sys

    import ament_index_python.packages as aip

    _put(places["share"] / "test_sequences" / "lateral.yaml")
    _put(places["src"] / "test_sequences" / "lateral.yaml")
    if failure == "not_found":
        def boom(name):
            raise aip.PackageNotFoundError(name)
        monkeypatch.setattr(aip, "get_package_share_directory", boom)
    elif failure == "no_env":
        monkeypatch.undo()  # real function, with no AMENT_PREFIX_PATH it raises OSError
        monkeypatch.chdir(places["cwd"])
        monkeypatch.setattr(resources, "_source_root", lambda: places["src"])
        monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    else:
        monkeypatch.setitem(sys.modules, "ament_index_python.packages", None)  # import fails
    assert resolve_resource("lateral.yaml", "test_sequences") == places["src"] / "test_sequences" / "lateral.yaml"


def test_not_in_checkout_and_not_installed(places, monkeypatch):
    import ament_index_python.packages as aip

    def boom(name):
        raise aip.PackageNotFoundError(name)

    monkeypatch.setattr(aip, "get_package_share_directory", boom)
    monkeypatch.setattr(resources, "_source_root", lambda: None)
    with pytest.raises(ResourceNotFoundError) as ei:
        resolve_resource("lateral.yaml", "test_sequences")
    assert ei.value.searched == [places["cwd"] / "lateral.yaml"]
    assert "bundled test_sequences: (none)" in str(ei.value)


def test_bad_arguments(places):
    with pytest.raises(ValueError):
        resolve_resource("x.yaml", "models")
    with pytest.raises(ValueError):
        resolve_resource("  ", "config")
    with pytest.raises(ValueError):
        bundled_names("sequences")


def test_real_source_root_is_this_checkout():
    # Run from the repo (or an editable install), the source tree is the repo root.
    assert resources._source_root() == Path(__file__).resolve().parents[1]
