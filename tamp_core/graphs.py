"""Feedback vertex sets of small directed graphs, exactly.

A directed graph here is a mapping from each vertex to the set of vertices its arcs point to.
Two users: the ``rearrange`` family's makespan lower bound (the objects of a minimum feedback
vertex set of its dependency graph each need a buffer), and the SMT planner, which skips the
horizons that the same argument rules out for the dependencies it has learnt. Their cyclic
components also find import cycles (``tests/test_import_cycles.py``).
"""

from __future__ import annotations

Graph = dict[str, set[str]]


def minimum_feedback_vertex_set(graph: Graph) -> set[str]:
    """A smallest set of vertices whose removal leaves ``graph`` (arcs ``v -> graph[v]``)
    acyclic: exact, by iterative deepening over the vertices of a shortest cycle, after
    removing every vertex that lies on no cycle (one strongly connected component at a time).
    """
    found = bounded_minimum_feedback_vertex_set(graph, None)
    assert found is not None, "an unbounded search always ends with a set"
    return found


def bounded_minimum_feedback_vertex_set(graph: Graph, budget: int | None) -> set[str] | None:
    """:func:`minimum_feedback_vertex_set`, or None once the search has visited ``budget``
    nodes (None: no limit). The search is exponential in the set's size, and on a dense
    50-object rearrangement it can take tens of seconds; a count of nodes, unlike a clock,
    gives the same answer on every machine, so a record that holds a bound means the same
    wherever it was made."""
    left = [budget]
    chosen: set[str] = set()
    for component in cyclic_components(graph):
        sub = {v: graph[v] & component for v in component}
        for k in range(1, len(component) + 1):
            try:
                found = _fvs_within(sub, k, left)
            except _OutOfBudget:
                return None
            if found is not None:
                chosen |= found
                break
    return chosen


class _OutOfBudget(Exception):
    """The search visited as many nodes as it was allowed."""


def _fvs_within(graph: Graph, k: int, left: list[int | None]) -> set[str] | None:
    """A feedback vertex set of at most ``k`` vertices, or None; each call spends one node of
    ``left[0]`` (when it is not None)."""
    if left[0] is not None:
        if left[0] <= 0:
            raise _OutOfBudget
        left[0] -= 1
    graph = _prune(graph)
    if not graph:
        return set()
    if k == 0:
        return None
    cycle = _shortest_cycle(graph)
    for v in cycle:
        rest = {u: outs - {v} for u, outs in graph.items() if u != v}
        found = _fvs_within(rest, k - 1, left)
        if found is not None:
            return found | {v}
    return None


def _prune(graph: Graph) -> Graph:
    """Without the vertices that lie on no cycle (no arc in, or no arc out), repeatedly."""
    graph = {v: set(outs) for v, outs in graph.items()}
    while True:
        has_in = {u for outs in graph.values() for u in outs}
        gone = {v for v, outs in graph.items() if not outs or v not in has_in}
        if not gone:
            return graph
        graph = {v: outs - gone for v, outs in graph.items() if v not in gone}


def _shortest_cycle(graph: Graph) -> list[str]:
    """The vertices of a shortest directed cycle (breadth first from every vertex)."""
    best: list[str] | None = None
    for source in sorted(graph):
        parent = {source: source}
        frontier = [source]
        found = None
        while frontier and found is None:
            nxt = []
            for u in frontier:
                for w in sorted(graph[u]):
                    if w == source:
                        found = u
                        break
                    if w not in parent:
                        parent[w] = u
                        nxt.append(w)
                if found is not None:
                    break
            frontier = nxt
        if found is not None:
            cycle = [found]
            while cycle[-1] != source:
                cycle.append(parent[cycle[-1]])
            if best is None or len(cycle) < len(best):
                best = cycle
    assert best is not None, "a pruned non-empty graph has a cycle"
    return best


def cyclic_components(graph: Graph) -> list[set[str]]:
    """The strongly connected components that hold a cycle: more than one vertex, or one with
    a self-loop (Tarjan's, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[set[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            advanced = False
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    advanced = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = set()
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.add(w)
                    if w == v:
                        break
                if len(component) > 1 or v in graph[v]:
                    out.append(component)
    return out
