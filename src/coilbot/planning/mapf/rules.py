"""Which moves two robots may make in the same phase: the one rule every layer calls.

Time advances in lock-step phases: in one phase every robot makes one move
``(u, v)`` of the graph, a hold being ``(u, u)``, moving linearly from the
position of ``u`` to that of ``v`` over the phase.  Whether two robots' moves
may share a phase is one function,

    rule.compatible(move_a, move_b) -> bool

of the two moves (pairs of node ids of ``rule.graph``).  Planners, the
validator, environments and the closed loop call nothing else to decide it,
so a rule derived from the physics (per move type separation plus coil
sharing) drops in as one more class with this method.  A rule must be
symmetric (``compatible(a, b) == compatible(b, a)``) and must refuse two
moves into the same node and two robots swapping nodes.

Optional hints a rule may offer, used only for speed:

``reach`` : float
    Moves whose start nodes are more than ``reach`` lattice units apart are
    always compatible.  Without it every pair of moves is examined.
``compatible_many(a_src, a_dst, b_src, b_dst) -> ndarray of bool``
    ``compatible`` over arrays of moves, elementwise.

Planners do not call ``compatible`` in their inner loops; they read the
:class:`ConflictTable` built once per rule by :func:`conflict_table`, which
asks ``compatible_many`` (or ``compatible``) about every pair of moves within
``reach``.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.spatial import cKDTree

from coilbot.errors import BadInput
from coilbot.planning.mapf.graph import Graph, Moves

#: Default separation, lattice units: 6 half-pitches = 15.12 mm on the paper's
#: board, its "approximately 15 mm apart at all times", until the
#: physics-derived rule replaces it.
DEFAULT_SEPARATION = 6.0

# Squared distances compare within this tolerance (lattice units squared):
# positions are integers, so exact ties (distance exactly k) are allowed.
_TOL = 1e-9


@runtime_checkable
class MoveRule(Protocol):
    """What planners need of a rule: its graph and :meth:`compatible`."""

    graph: Graph

    def compatible(self, move_a: tuple[int, int], move_b: tuple[int, int]) -> bool:
        """Whether two robots may make ``move_a`` and ``move_b`` in the same phase."""
        ...


def min_swept_distance(pa0, pa1, pb0, pb1) -> np.ndarray:
    """Smallest distance between two points moving linearly over one phase.

    Robot a goes from ``pa0`` to ``pa1`` while robot b goes from ``pb0`` to
    ``pb1``, both at constant speed over the same phase ``s ∈ [0, 1]``.

    Parameters
    ----------
    pa0, pa1, pb0, pb1 : array_like, shape (..., 2)
        Positions (any length unit).

    Returns
    -------
    ndarray, shape (...)
        ``min_s |(pa0 - pb0) + s ((pa1 - pa0) - (pb1 - pb0))|``.
    """
    d0 = np.asarray(pa0, dtype=float) - np.asarray(pb0, dtype=float)
    dd = (np.asarray(pa1, dtype=float) - pa0) - (np.asarray(pb1, dtype=float) - pb0)
    return np.sqrt(_min_dist2(d0, dd))


def _min_dist2(d0: np.ndarray, dd: np.ndarray) -> np.ndarray:
    # min over s in [0, 1] of |d0 + s dd|^2; the unconstrained minimiser is
    # s* = -d0.dd / |dd|^2, clipped to the phase.
    dd2 = np.sum(dd * dd, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(dd2 > 0, -np.sum(d0 * dd, axis=-1) / np.where(dd2 > 0, dd2, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)[..., None]
    e = d0 + s * dd
    return np.sum(e * e, axis=-1)


def _check_move(graph: Graph, move, what: str) -> tuple[int, int]:
    try:
        u, v = (int(x) for x in move)
    except (TypeError, ValueError):
        raise BadInput(f"{what} must be a pair of node ids (u, v), got {move!r}") from None
    if not (0 <= u < graph.n_nodes and 0 <= v < graph.n_nodes):
        raise BadInput(f"{what} {move!r} names a node outside 0..{graph.n_nodes - 1}")
    return u, v


@dataclass(frozen=True, eq=False)
class SeparationRule:
    """Robots stay at least ``k`` lattice units apart at every instant.

    Two moves are compatible when, moving linearly and simultaneously over
    the phase, the robots are never closer than ``k`` (Euclidean, lattice
    units; one unit is half a coil pitch, 2.52 mm on the paper's board), and
    they neither swap nodes nor share a target (implied for ``k > 0``).

    Parameters
    ----------
    graph : Graph
        The graph whose node positions the rule measures.
    k : float
        Separation, lattice units (default 6: 15.12 mm on the paper's board).
    """

    graph: Graph
    k: float = DEFAULT_SEPARATION

    def __post_init__(self) -> None:
        if isinstance(self.k, bool) or not isinstance(self.k, (int, float, np.integer, np.floating)) or not (
            0 <= float(self.k) < np.inf
        ):
            raise BadInput(f"separation must be a finite number of lattice units >= 0, got {self.k!r}")
        object.__setattr__(self, "k", float(self.k))

    @property
    def reach(self) -> float:
        """Start nodes farther apart than this are always compatible (lattice units)."""
        # The relative displacement over a phase is at most two steps long.
        return self.k + 2 * self.graph.max_step

    @cached_property
    def _xy(self) -> list[tuple[float, float]]:
        return [(float(r), float(c)) for r, c in self.graph.positions]

    def compatible(self, move_a, move_b) -> bool:
        """Whether the two moves keep the robots ``k`` apart throughout the phase."""
        (u, v), (x, y) = _check_move(self.graph, move_a, "move_a"), _check_move(self.graph, move_b, "move_b")
        if v == y or (u == y and v == x and u != v):
            return False
        xy = self._xy
        d0r, d0c = xy[u][0] - xy[x][0], xy[u][1] - xy[x][1]
        ddr = (xy[v][0] - xy[u][0]) - (xy[y][0] - xy[x][0])
        ddc = (xy[v][1] - xy[u][1]) - (xy[y][1] - xy[x][1])
        dd2 = ddr * ddr + ddc * ddc
        s = 0.0 if dd2 == 0 else min(1.0, max(0.0, -(d0r * ddr + d0c * ddc) / dd2))
        er, ec = d0r + s * ddr, d0c + s * ddc
        return er * er + ec * ec >= self.k**2 - _TOL

    def compatible_many(self, a_src, a_dst, b_src, b_dst) -> np.ndarray:
        """:meth:`compatible` elementwise over arrays of node ids, shape (n,) → (n,) bool."""
        P = self.graph.positions
        a_src, a_dst, b_src, b_dst = (np.asarray(x, dtype=np.int64) for x in (a_src, a_dst, b_src, b_dst))
        d2 = _min_dist2(P[a_src] - P[b_src], (P[a_dst] - P[a_src]) - (P[b_dst] - P[b_src]))
        swap = (a_src == b_dst) & (a_dst == b_src) & (a_src != a_dst)
        return (d2 >= self.k**2 - _TOL) & (a_dst != b_dst) & ~swap


@dataclass(frozen=True, eq=False)
class ClassicRule:
    """Standard MAPF conflicts only: no shared target (vertex), no swap (edge).

    Positions play no part; this is the rule of plain grid MAPF instances.
    """

    graph: Graph

    @property
    def reach(self) -> float:
        """A shared target or a swap needs start nodes at most two steps apart."""
        return 2 * self.graph.max_step

    def compatible(self, move_a, move_b) -> bool:
        """False for two moves into one node or two robots swapping nodes."""
        (u, v), (x, y) = _check_move(self.graph, move_a, "move_a"), _check_move(self.graph, move_b, "move_b")
        return v != y and not (u == y and v == x and u != v)

    def compatible_many(self, a_src, a_dst, b_src, b_dst) -> np.ndarray:
        """:meth:`compatible` elementwise over arrays of node ids."""
        a_src, a_dst, b_src, b_dst = (np.asarray(x, dtype=np.int64) for x in (a_src, a_dst, b_src, b_dst))
        return (a_dst != b_dst) & ~((a_src == b_dst) & (a_dst == b_src) & (a_src != a_dst))


@dataclass(frozen=True, eq=False)
class ConflictTable:
    """Every incompatible pair of moves of one rule, for the planners' inner loops.

    Attributes
    ----------
    moves : Moves
        The graph's move numbering.
    ptr, ids : ndarray, shapes (M + 1,) and (nnz,)
        Moves incompatible with move ``m``: ``ids[ptr[m]:ptr[m+1]]``, sorted.
    into_ptr, into_ids : ndarray, shapes (V + 1,) and (·,)
        Moves that end on node ``v`` (its hold and one from each neighbour).
    arrival_ptr, arrival_ids : ndarray, shapes (V + 1,) and (·,)
        Moves incompatible with *every* move into node ``v``: forbidden to
        everyone else whenever some robot arrives at ``v``, however it came.
    reach : float
        The rule's ``reach`` hint (``inf`` when it gave none).
    """

    moves: Moves
    ptr: np.ndarray
    ids: np.ndarray
    into_ptr: np.ndarray
    into_ids: np.ndarray
    arrival_ptr: np.ndarray
    arrival_ids: np.ndarray
    reach: float

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, ...]:
        """``(ptr, ids, into_ptr, into_ids, arrival_ptr, arrival_ids)``, as the compiled kernels take them."""
        return self.ptr, self.ids, self.into_ptr, self.into_ids, self.arrival_ptr, self.arrival_ids

    def conflicts(self, m: int) -> np.ndarray:
        """Move ids incompatible with move ``m``."""
        return self.ids[self.ptr[m]:self.ptr[m + 1]]

    def incompatible(self, a: int, b: int) -> bool:
        """Whether move ids ``a`` and ``b`` may not share a phase."""
        row = self.conflicts(a)
        k = np.searchsorted(row, b)
        return bool(k < len(row) and row[k] == b)


_TABLES: "weakref.WeakKeyDictionary[object, ConflictTable]" = weakref.WeakKeyDictionary()


def conflict_table(rule: MoveRule) -> ConflictTable:
    """The :class:`ConflictTable` of a rule, built once and cached on the rule object."""
    if not isinstance(rule, MoveRule):
        raise BadInput(f"a rule needs a .graph and a .compatible(move_a, move_b) method, got {type(rule).__name__}")
    try:
        return _TABLES[rule]
    except KeyError:
        pass
    table = _build_table(rule)
    _TABLES[rule] = table
    return table


def _candidate_pairs(graph: Graph, reach: float) -> np.ndarray:
    """Unordered node pairs (i <= j) within ``reach``, shape (n, 2)."""
    V = graph.n_nodes
    if np.isfinite(reach):
        pairs = cKDTree(graph.positions).query_pairs(reach + 1e-9, output_type="ndarray")
    else:
        i, j = np.triu_indices(V, k=1)
        pairs = np.stack([i, j], axis=1)
    same = np.stack([np.arange(V), np.arange(V)], axis=1)
    return np.concatenate([same, pairs.reshape(-1, 2)]).astype(np.int64)


def _incompatible_pairs(rule, moves: Moves, node_pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move-id pairs (a, b), a from the first node and b from the second, that the rule refuses."""
    deg = np.diff(moves.ptr)
    out_a, out_b = [], []
    many = getattr(rule, "compatible_many", None)
    for chunk in np.array_split(node_pairs, max(1, len(node_pairs) // 20000)):
        u, x = chunk[:, 0], chunk[:, 1]
        # every move of u against every move of x
        na, nb = deg[u], deg[x]
        rep = na * nb
        pair = np.repeat(np.arange(len(chunk)), rep)
        offs = np.arange(rep.sum()) - np.repeat(np.cumsum(rep) - rep, rep)
        a = moves.ptr[u][pair] + offs // nb[pair]
        b = moves.ptr[x][pair] + offs % nb[pair]
        if many is not None:
            ok = np.asarray(many(moves.src[a], moves.dst[a], moves.src[b], moves.dst[b]), dtype=bool)
        else:
            ok = np.array([rule.compatible((int(moves.src[p]), int(moves.dst[p])),
                                           (int(moves.src[q]), int(moves.dst[q])))
                           for p, q in zip(a, b)], dtype=bool)
        out_a.append(a[~ok])
        out_b.append(b[~ok])
    return np.concatenate(out_a), np.concatenate(out_b)


def _csr(rows: np.ndarray, cols: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR of the (row, col) pairs, rows 0..n-1, columns sorted and unique within a row."""
    width = int(cols.max()) + 1 if len(cols) else 1
    key = np.sort(rows.astype(np.int64) * width + cols)
    key = key[np.concatenate([[True], key[1:] != key[:-1]])] if len(key) else key
    rows, cols = key // width, key % width
    ptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int64)
    return ptr, cols.astype(np.int64)


def _build_table(rule) -> ConflictTable:
    graph = rule.graph
    moves = graph.moves
    reach = float(getattr(rule, "reach", np.inf))
    a, b = _incompatible_pairs(rule, moves, _candidate_pairs(graph, reach))
    M = moves.n_moves
    ptr, ids = _csr(np.concatenate([a, b]), np.concatenate([b, a]), M)
    V = graph.n_nodes
    into_ptr, into_ids = _csr(moves.dst, np.arange(M), V)
    arrival = []
    for v in range(V):
        common = None
        for m in into_ids[into_ptr[v]:into_ptr[v + 1]]:
            row = ids[ptr[m]:ptr[m + 1]]
            common = row if common is None else np.intersect1d(common, row, assume_unique=True)
        arrival.append(common)
    arrival_ptr = np.concatenate([[0], np.cumsum([len(x) for x in arrival])]).astype(np.int64)
    arrival_ids = np.concatenate(arrival).astype(np.int64)
    for arr in (ptr, ids, into_ptr, into_ids, arrival_ptr, arrival_ids):
        arr.setflags(write=False)
    return ConflictTable(moves, ptr, ids, into_ptr, into_ids, arrival_ptr, arrival_ids, reach)
