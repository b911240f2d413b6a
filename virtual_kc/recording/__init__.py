"""Working with recorded runs: ``virtual-kc export`` rebuilds results.csv and summary.json from
a run's MCAP alone (:mod:`virtual_kc.recording.export`)."""
