"""The training layer: a run as data (``runs``), its files in the cache (``checkpoints``),
the batches it draws (``sampler``), the one training loop (``loop``), the scheduler
that packs runs onto workers, and loading a trained run back (``snapshots``).
"""
