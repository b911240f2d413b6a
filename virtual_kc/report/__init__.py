"""Reports over runs and measurements: ``compare`` (``virtual-kc compare``). The run's own report
is still ``virtual_kc.report.run_report`` (issue 27 moves it here)."""
