"""Design studies: DOE, tolerance Monte Carlo and sensitivity over many variants of one model.

``virtual-kc study STUDY.yaml`` (see ``docs/studies.md``). The study file names the base model,
the test sequences each variant runs and the responses kept from them, the factors and the design;
the variants are solved in chunks on Dask (a local cluster by default, an existing one with
``--scheduler``) or serially, into a Parquet dataset with a summary and a report.

Dask and pyarrow are imported only when a study runs, never by ``import virtual_kc``.
"""
from .spec import Study, design_matrix, load_study, study_from_text  # noqa: F401


def run_study(*args, **kwargs):
    """:func:`virtual_kc.study.engine.run_study` (imported on first use)."""
    from .engine import run_study as _run
    return _run(*args, **kwargs)


__all__ = ["Study", "load_study", "study_from_text", "design_matrix", "run_study"]
