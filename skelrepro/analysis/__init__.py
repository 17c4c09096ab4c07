"""The notebooks' analyses, one module per notebook (``headline`` 02, ``studies`` 03 and 05,
``skeltnet`` 04, ``summary`` 06, ``cmu_gap`` 07, ``baselines`` 08 and 09). Each reads its
runs' evaluations through the run context (:mod:`skelrepro.experiments`) and turns them
into tables, figures and ledger rows; none imports another.
"""
