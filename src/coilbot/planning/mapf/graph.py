"""Graphs for multi-robot planning: node positions and CSR adjacency.

A :class:`Graph` is the plain, planner-facing view of a board: nodes are
``0..V-1``, each with a position in lattice units (``(r, c)``, half a coil
pitch per unit on a coil board, one cell per unit on a plain grid) and an
external label (the paper's 1-based state number on a coil board, the
row-major cell index on a grid).  Adjacency is undirected and stored in CSR
form without self-loops; holding (staying on a node) is always allowed and
is not an edge.  Obstacles are nodes removed from the graph, so a path can
never enter one.

Moves are numbered once per graph (:attr:`Graph.moves`): node ``u`` owns the
move ids ``move_ptr[u] .. move_ptr[u+1]-1``, the first of them its hold
``(u, u)``, then one move to each neighbour in CSR order.  Planners index
their constraint tables by move id.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from coilbot.errors import BadInput
from coilbot.layout import PITCH, Lattice

# Diagonal lattice steps of the waypoint board (centre <-> corner), in
# WAYPOINT_ACTIONS order (NE, SE, SW, NW).
_DIAGONALS = np.array([(-1, 1), (1, 1), (1, -1), (-1, -1)], dtype=np.int64)
# 4-connected grid steps (N, E, S, W).
_ORTHOGONAL = np.array([(-1, 0), (0, 1), (1, 0), (0, -1)], dtype=np.int64)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Moves:
    """Every move of a graph, numbered.

    Attributes
    ----------
    ptr : ndarray of int64, shape (V + 1,)
        Moves of node ``u`` are ids ``ptr[u] .. ptr[u+1]-1``; ``ptr[u]`` is the hold.
    src, dst : ndarray of int64, shape (M,)
        Node the move leaves and node it reaches (equal for a hold).
    """

    ptr: np.ndarray
    src: np.ndarray
    dst: np.ndarray

    @property
    def n_moves(self) -> int:
        """Number of moves M (holds included)."""
        return len(self.src)

    def hold(self, u) -> np.ndarray | int:
        """Move id of holding on node(s) ``u``."""
        return self.ptr[u]

    def find(self, u: int, v: int) -> int:
        """Move id of ``(u, v)``; -1 when ``v`` is neither ``u`` nor a neighbour of ``u``."""
        lo, hi = int(self.ptr[u]), int(self.ptr[u + 1])
        hit = np.flatnonzero(self.dst[lo:hi] == v)
        return lo + int(hit[0]) if len(hit) else -1

    def of_path(self, path: np.ndarray) -> np.ndarray:
        """Move ids along a path of node ids, shape (len(path) - 1,)."""
        path = np.asarray(path, dtype=np.int64)
        ids = np.array([self.find(int(u), int(v)) for u, v in zip(path[:-1], path[1:])], dtype=np.int64)
        if np.any(ids < 0):
            k = int(np.flatnonzero(ids < 0)[0])
            raise BadInput(f"path steps from node {path[k]} to {path[k + 1]}, which are not adjacent")
        return ids


@dataclass(frozen=True, eq=False)
class Graph:
    """An undirected graph with node positions.

    Build one with :func:`board_graph` (a coil board's waypoints) or
    :func:`grid_graph` (a 4-connected grid), or directly from arrays.

    Parameters
    ----------
    positions : ndarray of float, shape (V, 2)
        ``(r, c)`` of each node in lattice units.
    indptr : ndarray of int64, shape (V + 1,)
        CSR row pointers.
    indices : ndarray of int64, shape (E,)
        Neighbours of node ``u``: ``indices[indptr[u]:indptr[u+1]]``, sorted,
        no self-loops; every edge stored in both directions.
    labels : ndarray of int64, shape (V,)
        External name of each node (distinct).
    unit_m : float
        Metres per lattice unit (half the coil pitch on a board; 0 when the
        graph has no physical scale).
    name : str
        Free-form description.
    obstacles : tuple of int
        Labels removed from the graph (kept for messages and validation).
    """

    positions: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    labels: np.ndarray
    unit_m: float = 0.0
    name: str = "graph"
    obstacles: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=np.float64)
        indptr = np.asarray(self.indptr, dtype=np.int64)
        indices = np.asarray(self.indices, dtype=np.int64)
        labels = np.asarray(self.labels, dtype=np.int64)
        V = len(pos)
        if pos.ndim != 2 or pos.shape[1] != 2 or V == 0:
            raise BadInput(f"graph positions must have shape (V, 2) with V >= 1, got {pos.shape}")
        if indptr.shape != (V + 1,) or indptr[0] != 0 or np.any(np.diff(indptr) < 0) or indptr[-1] != len(indices):
            raise BadInput(f"graph indptr must be non-decreasing of length V + 1 = {V + 1} from 0 to len(indices)")
        if len(indices) and (indices.min() < 0 or indices.max() >= V):
            raise BadInput(f"graph neighbour indices must lie in 0..{V - 1}")
        src = np.repeat(np.arange(V), np.diff(indptr))
        if np.any(src == indices):
            raise BadInput("graph adjacency must not contain self-loops (holding is always allowed)")
        fwd = set(zip(src.tolist(), indices.tolist()))
        if len(fwd) != len(indices) or any((v, u) not in fwd for u, v in fwd):
            raise BadInput("graph adjacency must be undirected (each edge in both directions) without repeats")
        if labels.shape != (V,) or len(np.unique(labels)) != V:
            raise BadInput(f"graph labels must be {V} distinct integers")
        for name, arr in (("positions", pos), ("indptr", indptr), ("indices", indices), ("labels", labels)):
            object.__setattr__(self, name, _frozen(arr))

    @property
    def n_nodes(self) -> int:
        """Number of nodes V."""
        return len(self.positions)

    def neighbours(self, u: int) -> np.ndarray:
        """Neighbours of node ``u`` (node ids)."""
        return self.indices[self.indptr[u]:self.indptr[u + 1]]

    @cached_property
    def moves(self) -> Moves:
        """Every move (holds first within each node), numbered once."""
        V = self.n_nodes
        deg = np.diff(self.indptr)
        ptr = np.concatenate([[0], np.cumsum(deg + 1)]).astype(np.int64)
        src = np.repeat(np.arange(V, dtype=np.int64), deg + 1)
        dst = np.empty(len(src), dtype=np.int64)
        dst[ptr[:-1]] = np.arange(V)
        mask = np.ones(len(src), dtype=bool)
        mask[ptr[:-1]] = False
        dst[mask] = self.indices
        return Moves(_frozen(ptr), _frozen(src), _frozen(dst))

    @cached_property
    def _label_index(self) -> dict[int, int]:
        return {int(lab): k for k, lab in enumerate(self.labels)}

    def node(self, label, what: str = "state") -> int:
        """Node id of an external label; BadInput naming the problem otherwise."""
        if isinstance(label, bool) or not isinstance(label, (int, np.integer)):
            raise BadInput(f"{what} must be an integer label of {self.name}, got {label!r}")
        if int(label) in self.obstacles:
            raise BadInput(f"{what} {label} is an obstacle of {self.name}; remove it from the obstacles or choose "
                           f"another")
        try:
            return self._label_index[int(label)]
        except KeyError:
            lo, hi = int(self.labels.min()), int(self.labels.max())
            raise BadInput(f"{what} {label} is not a node of {self.name} (labels {lo}..{hi})") from None

    def distances(self, goal: int) -> np.ndarray:
        """Hop distance of every node to node ``goal``, shape (V,) int64; -1 where unreachable."""
        from coilbot.planning.mapf._kernels import bfs_distances

        goal = int(goal)
        cache = self._distance_cache
        if goal not in cache:
            mv = self.moves
            d = bfs_distances(mv.ptr, mv.dst, np.zeros(mv.n_moves, dtype=np.int16), goal)
            d.setflags(write=False)
            cache[goal] = d
        return cache[goal]

    @cached_property
    def _distance_cache(self) -> dict[int, np.ndarray]:
        return {}

    @cached_property
    def max_step(self) -> float:
        """Longest edge, lattice units (0 for a graph without edges)."""
        if not len(self.indices):
            return 0.0
        src = np.repeat(np.arange(self.n_nodes), np.diff(self.indptr))
        return float(np.max(np.linalg.norm(self.positions[self.indices] - self.positions[src], axis=1)))


def _from_points(points: np.ndarray, steps: np.ndarray, keep: np.ndarray, labels: np.ndarray, **kw) -> Graph:
    """Graph on the kept lattice ``points`` (K, 2) linked by ``steps`` (S, 2)."""
    points, labels = points[keep], labels[keep]
    lookup = {(int(r), int(c)): k for k, (r, c) in enumerate(points)}
    rows: list[list[int]] = []
    for r, c in points:
        rows.append(sorted(lookup[q] for q in ((int(r + dr), int(c + dc)) for dr, dc in steps) if q in lookup))
    indptr = np.concatenate([[0], np.cumsum([len(x) for x in rows])]).astype(np.int64)
    indices = np.array([v for x in rows for v in x], dtype=np.int64)
    return Graph(points.astype(np.float64), indptr, indices, labels, **kw)


def board_graph(n: int, obstacles: Iterable[int] = (), *, pitch: float = PITCH) -> Graph:
    """The waypoint graph of an ``n``×``n`` coil board.

    Nodes are the board's waypoints (coil centres and corners) in the paper
    numbering, labelled by their 1-based state number; edges are the
    diagonal lattice steps centre ↔ corner.  Positions are lattice ``(r, c)``.

    Parameters
    ----------
    n : int
        Coils per side.
    obstacles : iterable of int
        Blocked states (paper numbers), removed from the graph.
    pitch : float
        Coil pitch, m (one lattice unit is half of it).
    """
    lat = Lattice(n, pitch=pitch)
    numbers = np.arange(1, lat.n_waypoints + 1, dtype=np.int64)
    blocked = set()
    for o in obstacles:
        if isinstance(o, bool) or not isinstance(o, (int, np.integer)) or not 1 <= int(o) <= lat.n_waypoints:
            raise BadInput(f"obstacle must be a waypoint state in 1..{lat.n_waypoints} of a {n}x{n} board, got {o!r}")
        blocked.add(int(o))
    keep = ~np.isin(numbers, sorted(blocked))
    return _from_points(
        lat.waypoints, _DIAGONALS, keep, numbers,
        unit_m=pitch / 2, name=f"the {n}x{n} board's waypoint graph", obstacles=tuple(sorted(blocked)),
    )


def grid_graph(height: int, width: int, obstacles: Iterable = ()) -> Graph:
    """A 4-connected grid of ``height`` × ``width`` cells.

    Nodes are the free cells, labelled by their row-major index
    ``r * width + c``, at position ``(r, c)``.

    Parameters
    ----------
    height, width : int
        Grid size.
    obstacles : iterable of int or (int, int)
        Blocked cells, as row-major indices or ``(r, c)`` pairs.
    """
    for what, x in (("height", height), ("width", width)):
        if isinstance(x, bool) or not isinstance(x, (int, np.integer)) or x < 1:
            raise BadInput(f"grid {what} must be a positive integer, got {x!r}")
    cells = np.array([(r, c) for r in range(height) for c in range(width)], dtype=np.int64)
    blocked = set()
    for o in obstacles:
        if isinstance(o, (tuple, list, np.ndarray)) and len(o) == 2:
            r, c = int(o[0]), int(o[1])
            if not (0 <= r < height and 0 <= c < width):
                raise BadInput(f"obstacle cell ({r}, {c}) is off the {height}x{width} grid")
            blocked.add(r * width + c)
        elif isinstance(o, (int, np.integer)) and not isinstance(o, bool) and 0 <= int(o) < height * width:
            blocked.add(int(o))
        else:
            raise BadInput(f"obstacle must be a cell index in 0..{height * width - 1} or an (r, c) pair, got {o!r}")
    labels = np.arange(height * width, dtype=np.int64)
    keep = ~np.isin(labels, sorted(blocked))
    if not keep.any():
        raise BadInput(f"every cell of the {height}x{width} grid is an obstacle")
    return _from_points(
        cells, _ORTHOGONAL, keep, labels, name=f"the {height}x{width} grid", obstacles=tuple(sorted(blocked)),
    )
