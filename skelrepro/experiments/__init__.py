"""The experiments layer: the profiles, the plan of runs per table and what it costs, the
results store's records and their fill, the run context, and the evaluation helpers the
notebooks' analyses share (``evaldata``, ``rows``, ``claims``; the analyses themselves are
:mod:`skelrepro.analysis`).
"""
