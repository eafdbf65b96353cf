"""The order of a lowered function's statements: few values live at once.

CSE leaves the temporaries in the order the derivation created them, each just before
its first reader, and the output entries at the end. gcc at -O2 does not reorder
straight-line code before register allocation on x86, so a value computed long before
its use is held in a register or spilled to the stack and reloaded: in the Panda's
inverse_dynamics_derivatives (5 877 operations) two in five instructions were such
loads, stores and moves. `schedule` reorders the statements, each still after those it
reads, by a greedy list schedule: of the statements whose operands are all computed,
it emits next the one that ends the most live ranges (a value's range ends at its last
reader) less the one it starts (an output entry starts none); ties go to the one a
depth-first walk from the outputs needs first. The arithmetic of every statement is
unchanged; only its place moves.

Measured in C from Python (this machine, ns per call, before -> after): the Panda's
inverse_dynamics_derivatives 654 -> 618, forward_dynamics_derivatives 1 093 -> 1 002,
dynamics 227 -> 210, M 115 -> 111; its machine code 49.6 -> 43.8 kB.

The order is for code that a CPU runs as one long stream, the single-state C
functions, where the front end and the spills set the time. The SIMD lane loops keep
CSE's order: there eight states share each instruction, the body is latency-bound, and
this order made some faster and some slower (per state, the Puma 560's M 38 -> 28 ns,
its coriolis 45 -> 52 ns). An output entry is placed right after the last statement it
reads (`stores`), so that its value need not stay live to the end.
"""

from __future__ import annotations

import heapq

import sympy as sp


def schedule(body: list[tuple[sp.Symbol, sp.Expr]], outputs: list[sp.Expr]
             ) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(order, stores): `order` the positions in `body` of its (symbol, expression)
    statements in an order where each follows the statements whose symbols it reads;
    `stores`, for each entry of `outputs`, the number of statements of that order that
    precede its store (every one it reads). Symbols defined outside `body` (arguments,
    locals) are taken as given. Deterministic: ties are broken by positions, never by
    hashing."""
    count = len(body)
    index = {s: k for k, (s, _) in enumerate(body)}
    # nodes 0..count-1: the statements; count..: the output entries
    reads = [sorted({index[x] for x in sp.sympify(e).free_symbols if x in index})
             for e in [e for _, e in body] + list(outputs)]
    total = len(reads)
    readers: list[list[int]] = [[] for _ in range(total)]
    for k, rs in enumerate(reads):
        for j in rs:
            readers[j].append(k)
    rank = _depth_first_rank(reads, count)
    left = [len(r) for r in readers]             # readers not yet emitted
    waiting = [len(r) for r in reads]            # operands not yet computed
    order: list[int] = []

    def key(k: int) -> tuple[int, int]:
        ends = sum(1 for j in reads[k] if left[j] == 1)
        starts = 1 if k < count and readers[k] else 0
        return (starts - ends, rank[k])

    heap = [(key(k), k) for k in range(total) if waiting[k] == 0]
    heapq.heapify(heap)
    done = [False] * total
    while heap:
        stale, k = heapq.heappop(heap)
        if done[k]:
            continue
        fresh = key(k)
        if fresh != stale:          # it has become an operand's last reader since
            heapq.heappush(heap, (fresh, k))
            continue
        done[k] = True
        order.append(k)
        for j in reads[k]:
            left[j] -= 1
            if left[j] == 1:                     # its last reader, if ready, now ends it
                last = next(r for r in readers[j] if not done[r])
                if waiting[last] == 0:
                    heapq.heappush(heap, (key(last), last))
        for r in readers[k]:
            waiting[r] -= 1
            if waiting[r] == 0:
                heapq.heappush(heap, (key(r), r))
    if len(order) != total:
        raise AssertionError("eomgen.codegen.schedule: the statements read each other")
    placed, stores = [], [0] * len(outputs)
    for k in order:
        if k < count:
            placed.append(k)
        else:
            stores[k - count] = len(placed)
    return tuple(placed), tuple(stores)


def _depth_first_rank(reads: list[list[int]], count: int) -> list[int]:
    """Each node's place in a post-order walk from the outputs (in their order, then
    any statement no output reads), operands with more operands of their own first
    (Sethi and Ullman's rule, by a cheap measure)."""
    total = len(reads)
    rank = [-1] * total
    seen = [False] * total
    next_rank = 0
    for root in list(range(count, total)) + list(range(count)):
        if seen[root]:
            continue
        seen[root] = True
        stack = [(root, iter(sorted(reads[root], key=lambda j: (-len(reads[j]), j))))]
        while stack:
            node, children = stack[-1]
            child = next((c for c in children if not seen[c]), None)
            if child is None:
                stack.pop()
                rank[node] = next_rank
                next_rank += 1
                continue
            seen[child] = True
            stack.append((child, iter(sorted(reads[child], key=lambda j: (-len(reads[j]), j)))))
    return rank
