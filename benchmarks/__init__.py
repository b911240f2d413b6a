"""virtual_kc performance benchmarks (issue #7): ``python -m benchmarks [--smoke] [--out FILE]``.

Every figure is measured in one run, on this machine, against a baseline measured in the same
run: :mod:`benchmarks.baseline`, a faithful transcription of the paper's Fig. 3 Newton code on our
own residual. The run prints a table and writes ``benchmarks/results.json`` (machine, date,
every case, the agreement of the two solvers, and the targets of issue #7 as met / not met).

Modules:

- :mod:`benchmarks.machine`: CPU, cores, Python, numpy/scipy, BLAS (threadpoolctl if installed);
- :mod:`benchmarks.baseline`: the paper's algorithm (forward differences, 3 load steps, 1e-5);
- :mod:`benchmarks.synthetic`: larger synthetic models (several double-wishbone corners);
- :mod:`benchmarks.cases`: the measured cases;
- :mod:`benchmarks.e2e`: whole ``rig`` / ``virtual-kc run`` processes, wall time and peak RSS;
- :mod:`benchmarks.report`: the table and the target evaluation.

No timing is asserted by any test: ``tests/test_benchmarks_smoke.py`` only checks that the smoke
run produces every section and that the two solvers agree.
"""
