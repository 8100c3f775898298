"""The connection graph of a system: feedthrough edges, the Gauss-Seidel order and algebraic loops.

**Order.** The base order is the annotation's ``order`` or the SSD element order. A connection whose source output
depends *instantly* on a connected input of its component (``ModelStructure/Outputs/Unknown@dependencies``; a
missing attribute = all inputs) is a *feedthrough edge*; the computed order is the base order, topologically
adjusted (stable, smallest base index first) so that a component with a feedthrough output runs before the
components it feeds. A cycle of feedthrough edges is broken at its first component in the base order.
Variable-level cycles through feedthrough outputs are *algebraic loops* (:func:`algebraic_loops`); the master
reports them, iterates them during initialization and, during stepping, they see one step of delay on the edge that
runs against the order.

Pure functions of a validated :class:`~trailarm.cosim.ssp.System`: no FMU is loaded here.
"""

from __future__ import annotations

from .ssp import System


def connected_inputs(system: System) -> dict[str, set[str]]:
    """Component name -> the names of its inputs that a connection feeds."""
    out: dict[str, set[str]] = {name: set() for name in system.components}
    for conn in system.connections:
        out[conn.end_element].add(conn.end_connector)
    return out


def feedthrough_edges(system: System) -> list[tuple[str, str, str]]:
    """Connections whose source output depends instantly on a connected input of its component.

    Returns (start component, end component, connection text) triples, in connection order.
    """
    connected = connected_inputs(system)
    components = system.bound()
    edges = []
    for conn in system.connections:
        deps = components[conn.start_element].model.feedthrough.get(conn.start_connector, ())
        if any(d in connected[conn.start_element] for d in deps):
            edges.append((conn.start_element, conn.end_element, str(conn)))
    return edges


def gauss_seidel_order(system: System, base_order: list[str]) -> tuple[list[str], list[str]]:
    """Topologically adjust ``base_order`` so feedthrough producers run before their consumers.

    Returns (order, notes): notes explain every reordering and every broken feedthrough cycle.
    """
    preds: dict[str, set[str]] = {name: set() for name in base_order}
    for a, b, _ in feedthrough_edges(system):
        if a != b:
            preds[b].add(a)
    order: list[str] = []
    notes: list[str] = []
    remaining = list(base_order)
    while remaining:
        left = set(remaining)
        ready = [n for n in remaining if not (preds[n] & left)]
        if ready:
            pick = ready[0]
        else:
            pick = remaining[0]
            cycle = [n for n in remaining if preds[n] & left]
            notes.append(f"feedthrough cycle among {', '.join(cycle)}: '{pick}' runs first and sees the outputs of "
                         f"{', '.join(sorted(preds[pick] & left))} one step late")
        if pick != remaining[0] and ready:
            notes.append(f"'{pick}' runs before '{remaining[0]}' because it feeds "
                         f"{', '.join(sorted(n for n in remaining if pick in preds[n]))} through a feedthrough output")
        order.append(pick)
        remaining.remove(pick)
    return order, notes


def algebraic_loops(system: System) -> list[list[str]]:
    """Cycles of direct-feedthrough dependencies at variable level (``comp.var`` names, each cycle once).

    Graph: connection ``start -> end``; inside a component, input ``u -> output y`` when y depends on u instantly.
    Each strongly connected component with a cycle yields one representative cycle.
    """
    graph: dict[str, list[str]] = {}
    for conn in system.connections:
        graph.setdefault(conn.start, []).append(conn.end)
    connected = connected_inputs(system)
    for cname, comp in system.bound().items():
        for out, deps in comp.model.feedthrough.items():
            for u in deps:
                if u in connected[cname]:
                    graph.setdefault(f"{cname}.{u}", []).append(f"{cname}.{out}")
    # Tarjan's strongly connected components (iterative)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    sccs: list[list[str]] = []
    counter = 0
    for root in list(graph):
        if root in index:
            continue
        work = [(root, iter(graph.get(root, ())))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(graph.get(child, ()))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                scc = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    scc.append(w)
                    if w == node:
                        break
                if len(scc) > 1 or node in graph.get(node, ()):
                    sccs.append(scc)
    loops: list[list[str]] = []
    for scc in sccs:
        members = set(scc)
        start = min(scc)
        # shortest cycle back to start inside the SCC (BFS)
        parent: dict[str, str | None] = {start: None}
        queue = [start]
        found: str | None = None
        while queue and found is None:
            nxt = []
            for node in queue:
                for child in graph.get(node, ()):
                    if child == start:
                        found = node
                        break
                    if child in members and child not in parent:
                        parent[child] = node
                        nxt.append(child)
                if found is not None:
                    break
            queue = nxt
        cycle = []
        at = found
        while at is not None:
            cycle.append(at)
            at = parent[at]
        loops.append(list(reversed(cycle)))
    return loops


def loop_text(loop: list[str]) -> str:
    """``"a.u -> a.y -> b.u -> a.u"``: an algebraic loop as text, back to its start."""
    return " -> ".join([*loop, loop[0]])
