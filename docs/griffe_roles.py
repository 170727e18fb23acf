"""A griffe extension for the API reference (mkdocs.yml, mkdocstrings' ``extensions``): the docstrings cite
names with Sphinx roles (``:func:`simulate```, ``:class:`Rig```); Markdown has none, so each role becomes
inline code (``simulate``). Nothing else in a docstring changes."""

from __future__ import annotations

import re

from griffe import Extension

ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|obj|exc|const):`~?([^`]+)`")


class SphinxRoles(Extension):
    def _fix(self, obj) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(r"`\1`", obj.docstring.value)

    def on_instance(self, *, obj, **kwargs) -> None:  # modules, classes, functions, attributes
        self._fix(obj)

    def on_package(self, *, pkg, **kwargs) -> None:  # the root package, once loaded
        self._fix(pkg)
