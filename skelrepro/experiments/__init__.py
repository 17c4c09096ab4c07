"""The experiments layer: profiles, the plan of runs per table, the run context, and one
module per notebook (``headline`` 02, ``studies`` 03 and 05, ``skeltnet`` 04,
``summary`` 06, ``cmu_gap`` 07, ``baselines`` 08 and 09) over shared evaluation
helpers (``evaldata``).
"""
