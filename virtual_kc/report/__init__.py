"""Reports over runs and measurements: ``compare`` (``virtual-kc compare``). The run's own report
is still ``virtual_kc.kc.report`` (issue 27 moves it here)."""
