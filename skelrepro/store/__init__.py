"""The results store: every run's evaluations as committed data (record.py)."""
