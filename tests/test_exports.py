"""Every package's ``__all__`` is sorted and every exported name resolves."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import cbdsl


def _modules() -> list[str]:
    names = ["cbdsl"]
    for info in pkgutil.walk_packages(cbdsl.__path__, prefix="cbdsl."):
        if not info.name.endswith("__main__"):
            names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _modules())
def test_all_is_sorted_and_resolves(name: str) -> None:
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", None)
    assert exported is not None, f"{name} has no __all__"
    assert list(exported) == sorted(exported), f"{name}.__all__ is not sorted"
    assert len(set(exported)) == len(exported), f"{name}.__all__ repeats a name"
    for attr in exported:
        assert hasattr(module, attr), f"{name}.__all__ names {attr!r}, which does not exist"
