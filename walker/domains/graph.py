"""The walk's domain graph: the registered domains and the guards that lead from one to the next."""

from __future__ import annotations

from dataclasses import dataclass

from kneewalker.walker.domains.base import ContactDomain, Guard
from kneewalker.walker.domains.double_support import DoubleSupport
from kneewalker.walker.domains.rolling import RollingSupport
from kneewalker.walker.domains.sliding import SlidingSupport
from kneewalker.walker.errors import InvalidArgumentError

#: Registered domain classes by name: adding a domain is its class and one line here.
DOMAINS: dict[str, type[ContactDomain]] = {
    RollingSupport.name: RollingSupport,
    SlidingSupport.name: SlidingSupport,
    DoubleSupport.name: DoubleSupport,
}


@dataclass(frozen=True)
class Edge:
    """One transition of the graph: from a domain, through a guard, into another (or "failure")."""

    source: str
    guard: Guard

    @property
    def target(self) -> str:
        """The domain the guard's reset map leads into (or "failure")."""
        return self.guard.target


def domain_class(name: str) -> type[ContactDomain]:
    """The registered domain class called ``name`` (InvalidArgumentError naming the registered ones otherwise)."""
    try:
        return DOMAINS[name]
    except KeyError:
        raise InvalidArgumentError(f"no contact domain named {name!r}; registered: {', '.join(DOMAINS)}") from None


def edges() -> tuple[Edge, ...]:
    """Every transition of the registered domains, in registration order; each target is registered or
    "failure" (InvalidArgumentError otherwise)."""
    out = []
    for name, cls in DOMAINS.items():
        for guard in cls.guards:
            if guard.target != "failure" and guard.target not in DOMAINS:
                raise InvalidArgumentError(f"domain {name!r}: its guard {guard.kind!r} leads to {guard.target!r}, "
                                           "which is not registered")
            out.append(Edge(name, guard))
    return tuple(out)


def mermaid() -> str:
    """The graph as a Mermaid flowchart (text, for a page or notebook that renders Mermaid; the site draws the graph
    with :func:`kneewalker.viz.plots.plot_domain_graph`)."""
    ids = {name: f"d{i}" for i, name in enumerate(DOMAINS)} | {"failure": "fail"}
    lines = ["flowchart LR"]
    lines += [f'    {ids[name]}["{name}"]' for name in DOMAINS]
    lines.append('    fail(["failure"])')
    for edge in edges():
        label = f"{edge.guard.kind} ({edge.guard.foot})" + ("" if edge.guard.reset == "none" else
                                                           f" / {edge.guard.reset}")
        lines.append(f'    {ids[edge.source]} -->|"{label}"| {ids[edge.target]}')
    return "\n".join(lines)
