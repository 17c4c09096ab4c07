"""The reporting layer: the paper's numbers, tidy tables and their files, provenance,
figures, exported predictions and the display names of methods.
"""
