"""mkdocs hook: show the docstrings' Sphinx roles (``:func:`~a.b.c```) as plain code (``c``).

The numpydoc docstrings cross-reference with Sphinx roles, which Markdown
renders as the role's name followed by code; this drops the role and, as
Sphinx does for a leading ``~``, keeps only the last part of the name.
"""

import re

_ROLE = re.compile(r":(?:attr|class|data|exc|func|meth|mod|obj):<code>(~?)([^<]*)</code>")


def _code(match: re.Match) -> str:
    name = match.group(2)
    return f"<code>{name.rsplit('.', 1)[-1] if match.group(1) else name}</code>"


def on_page_content(html: str, **kwargs) -> str:
    return _ROLE.sub(_code, html)
