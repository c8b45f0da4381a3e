"""The coupling schemes, one module each, and their registry.

:data:`SCHEMES` maps a name (``coupling.scheme``) to its
:class:`~orchestrator.master.schemes.base.Scheme`; the execution, the scenario schema, the
runners, the coupling study and the command line take the schemes from it. Adding a
scheme is a module in this package that defines its ``SCHEME`` and one line in
:data:`SCHEMES` (see ``docs/architecture.md``, "Add a scheme").
"""

from __future__ import annotations

from typing import Any

from orchestrator.master.schemes import gauss_seidel, iterative, jacobi, monolithic
from orchestrator.master.schemes.base import Option, Scheme

#: The coupling schemes by name, in the order the documentation and the study list them.
SCHEMES: dict[str, Scheme] = {
    jacobi.NAME: jacobi.SCHEME,
    gauss_seidel.NAME: gauss_seidel.SCHEME,
    iterative.NAME: iterative.SCHEME,
    monolithic.NAME: monolithic.SCHEME,
}
#: The scheme of a scenario that names none.
DEFAULT = gauss_seidel.NAME


def get_scheme(name: str) -> Scheme:
    """The scheme called ``name``.

    Raises
    ------
    ValueError
        No scheme of that name (the message lists the known ones).
    """
    scheme = SCHEMES.get(name) if isinstance(name, str) else None
    if scheme is None:
        known = tuple(SCHEMES)
        raise ValueError(f"unknown coupling scheme {name!r} (expected one of {known})")
    return scheme


def reference_scheme() -> Scheme:
    """The monolithic reference of the coupled kite-platform scenario."""
    return next(s for s in SCHEMES.values() if s.reference)


def system_schemes() -> tuple[str, ...]:
    """The schemes a ``kind: system`` scenario may use (every one but the reference)."""
    return tuple(n for n, s in SCHEMES.items() if not s.reference)


def scheme_options() -> list[Option]:
    """The options of every scheme, each once, in registry order."""
    seen: dict[str, Option] = {}
    for scheme in SCHEMES.values():
        for o in scheme.options:
            seen.setdefault(o.name, o)
    return list(seen.values())


def study_variants() -> dict[str, tuple[str, int]]:
    """The variants of the coupling study: key -> (scheme, input approximation order),
    each scheme's ``study_orders`` (``jacobi_zoh``, ..., ``iterative``), in registry order."""
    return {k: v for scheme in SCHEMES.values() for k, v in scheme.variants().items()}


def markdown_table() -> str:
    """The registry as a Markdown table (``docs/architecture.md``, "Add a scheme"): each
    scheme's summary, backend, needs and options."""
    rows = ["| scheme | what it does | backend | needs | options |", "|---|---|---|---|---|"]
    for name, s in SCHEMES.items():
        needs = []
        if s.needs_rollback:
            needs.append("units that save and restore their state")
        if s.reference:
            needs.append("the builtin units in process; coupled scenarios only")
        if s.internal_step:
            needs.append("H = the internal step")
        backend = "compiled or Python" if s.compiled else "Python"
        options = ", ".join(f"`{o.name}` = {o.default!r}" for o in s.options) or "-"
        rows.append(
            f"| `{name}` | {s.summary} | {backend} | {'; '.join(needs) or '-'} | {options} |"
        )
    return "\n".join(rows)


def option_field(scheme: str, name: str) -> Any:
    """The scenario field of option ``name`` of ``scheme`` (its default, unit, doc and
    bounds as the scheme declares them)."""
    return SCHEMES[scheme].option_field(name)


__all__ = [
    "DEFAULT",
    "SCHEMES",
    "Option",
    "Scheme",
    "get_scheme",
    "markdown_table",
    "option_field",
    "reference_scheme",
    "scheme_options",
    "study_variants",
    "system_schemes",
]
