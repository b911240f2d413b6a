"""Output sinks over the StepRecord stream (ROS topics, MCAP, Rerun, CSV).

Every sink is a context manager with ``open()``, ``write(step)`` and ``close()``; see
docs/CONTRACT.md. Sinks are imported from their own modules (e.g.
``virtual_kc.sinks.rerun_sink``) so that an optional dependency of one sink is never needed by
another.
"""
