"""The outputs for people: the run's report (``run_report``: HTML; ``plots``: its PNGs; ``drawing``:
the geometry drawings), the modes report, the axle figures' tables and ``compare`` (``virtual-kc compare``)."""
