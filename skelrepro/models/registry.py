"""Every model family, by name: the one list the rest of the harness reads.

Adding a family is its model file (with its :class:`~skelrepro.models.family.Family`
record) plus one entry here, and its tables' entries in the experiment plan.
"""
from __future__ import annotations

from skelrepro.models import crnn, css, merging, rrnn, skelnet
from skelrepro.models.family import Family

FAMILIES: dict[str, Family] = {f.name: f for f in (
    skelnet.FAMILY, crnn.FAMILY, merging.FAMILY, rrnn.FAMILY, css.FAMILY)}


def get_family(name: str) -> Family:
    try:
        return FAMILIES[name]
    except KeyError:
        raise ValueError(f"unknown model family {name!r}; known: {', '.join(FAMILIES)}") from None


def register(family: Family) -> None:
    """Add a family (an extension, or a test's): its name must be new, and it must keep the
    contract (Family.check; tests/test_family.py holds the built-in ones to it)."""
    if family.name in FAMILIES:
        raise ValueError(f"model family {family.name!r} is registered already")
    family.check()
    FAMILIES[family.name] = family
