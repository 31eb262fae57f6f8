"""Monte-Carlo sweeps: ``--set`` overrides, run tables and statistics (pure; the Ray driver
is ``diagrams/sweep.py``)."""
