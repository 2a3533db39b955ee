"""Updating the Delaunay triangulation of moving generators: Algorithm 1, section 2.5.

Given DT_{k-1} of P_{k-1} and the new positions P_k:

1. Orientation certificates (eq. 30): a triangle passes if CCW(P_i, P_j, P_k) keeps its sign.
   Only triangles with a moving vertex can fail, so only those are checked.
2. While a certificate fails, remove a moving vertex of the failing triangle (Delaunay
   deletion, done in the old coordinates where the triangulation is valid) and store it.
3. The rest is now an embedding under P_k: Lawson edge flips turn it into a DT.
4. Re-insert the removed generators at their new positions (Bowyer-Watson).

The triangulation of the plane is closed with one ghost vertex at infinity (index n):
ghost triangle (p, q, G) means hull edge p -> q with the outside on its left. The ghost
"circumcircle" of (p, q, G) is the open half plane left of p -> q, so flips and insertions
treat hull changes exactly like interior ones, and the certificate of a ghost pair is the
convexity of the hull at their shared vertex. Topology is an edge -> apex map: (a, b) -> c
for every CCW triangle (a, b, c).

Degenerate positions: four or more cocircular generators get one of their (equally
Delaunay) triangulations, not necessarily scipy's; a generator that lands on a hull edge
splits it (the ghost circumcircle includes the open edge). Coincident generators raise
``ValueError``. If a step would leave fewer than three generators or meets a degenerate
hole, the triangulation is rebuilt with scipy and the step reports ``rebuilt=True``; if the
new positions are all collinear (no triangulation), ``ValueError`` is raised and the
previous triangulation is kept.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import Delaunay


class _Degenerate(Exception):
    pass


@dataclass(frozen=True)
class UpdateStats:
    """What one :meth:`KineticDelaunay.update` did."""

    moved: int                        # generators whose position changed
    removed: int                      # moving generators removed to restore an embedding
    flips: int                        # Lawson flips (step 3) plus insertion cavities' size
    certificate_checks: int           # orientation certificates evaluated (eq. 30)
    rebuilt: bool = False             # fell back to a scipy rebuild (degenerate step)


def _check_points(points: ArrayLike) -> NDArray[np.float64]:
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 2 or len(P) < 3 or not np.all(np.isfinite(P)):
        raise ValueError(f"need (n, 2) finite generators with n >= 3, got shape {P.shape}")
    if len(np.unique(P, axis=0)) != len(P):
        raise ValueError("coincident generators: the Delaunay triangulation needs distinct "
                         "points")
    return P


class KineticDelaunay:
    """Delaunay triangulation of n generators kept up to date by Algorithm 1."""

    def __init__(self, points: ArrayLike, *, seed: int = 0) -> None:
        self._rng = random.Random(seed)
        self._build(_check_points(points))

    # -- construction --------------------------------------------------------------------
    def _build(self, P: NDArray[np.float64]) -> None:
        # triangulate first: a degenerate set must leave the current state untouched
        try:
            simplices = Delaunay(P).simplices
        except Exception as exc:  # QhullError: all collinear
            raise ValueError(f"generators are degenerate (collinear?): {exc}") from None
        n = len(P)
        self.n = n
        self.G = n
        self.P = P.copy()
        self.x = P[:, 0].tolist() + [0.0]
        self.y = P[:, 1].tolist() + [0.0]
        self.apex: dict[tuple[int, int], int] = {}
        self.out = [-1] * (n + 1)
        for a, b, c in simplices.tolist():
            if self._orient(a, b, c) < 0:
                b, c = c, b
            self._add(a, b, c)
        for (a, b) in list(self.apex):
            if (b, a) not in self.apex and a != self.G and b != self.G:
                self._add(b, a, self.G)

    def _add(self, a: int, b: int, c: int) -> None:
        ap = self.apex
        ap[(a, b)] = c
        ap[(b, c)] = a
        ap[(c, a)] = b
        self.out[a], self.out[b], self.out[c] = b, c, a

    def _remove(self, a: int, b: int, c: int) -> None:
        ap = self.apex
        del ap[(a, b)], ap[(b, c)], ap[(c, a)]

    # -- predicates (eq. 30 and the in-circle determinant) ---------------------------------
    def _orient(self, a: int, b: int, c: int) -> float:
        x, y = self.x, self.y
        return (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])

    def _incircle(self, a: int, b: int, c: int, d: int) -> float:
        x, y = self.x, self.y
        adx, ady = x[a] - x[d], y[a] - y[d]
        bdx, bdy = x[b] - x[d], y[b] - y[d]
        cdx, cdy = x[c] - x[d], y[c] - y[d]
        return ((adx * adx + ady * ady) * (bdx * cdy - cdx * bdy)
                - (bdx * bdx + bdy * bdy) * (adx * cdy - cdx * ady)
                + (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady))

    def _in_circle(self, a: int, b: int, c: int, p: int) -> bool:
        """p strictly inside the (ghost-generalised) circumcircle of CCW (a, b, c)."""
        G = self.G
        if a == G:
            a, b, c = b, c, a
        elif b == G:
            a, b, c = c, a, b
        if c == G:
            o = self._orient(a, b, p)
            if o != 0.0:
                return o > 0
            # p on the hull line: inside iff strictly between a and b, so that a point on a
            # hull edge splits it instead of leaving a flat triangle (Shewchuk's ghost rule)
            x, y = self.x, self.y
            along = (x[p] - x[a]) * (x[b] - x[a]) + (y[p] - y[a]) * (y[b] - y[a])
            return 0.0 < along < (x[b] - x[a]) ** 2 + (y[b] - y[a]) ** 2
        return self._incircle(a, b, c, p) > 0

    # -- topology helpers ----------------------------------------------------------------
    def _star(self, v: int) -> list[int]:
        """Link vertices of v in CCW order."""
        w0 = self.out[v]
        if (v, w0) not in self.apex:
            w0 = next(b for (a, b) in self.apex if a == v)   # slow path, rare
            self.out[v] = w0
        link, w = [], w0
        while True:
            link.append(w)
            w = self.apex[(v, w)]
            if w == w0:
                return link

    def _flip(self, a: int, b: int) -> tuple[int, int]:
        c, d = self.apex[(a, b)], self.apex[(b, a)]
        self._remove(a, b, c)
        self._remove(b, a, d)
        self._add(c, a, d)
        self._add(d, b, c)
        return c, d

    def _lawson(self, stack: list[tuple[int, int]]) -> int:
        flips = 0
        ap = self.apex
        while stack:
            a, b = stack.pop()
            c = ap.get((a, b))
            if c is None:
                continue
            d = ap[(b, a)]
            if d != self.G and self._in_circle(a, b, c, d):
                self._flip(a, b)
                flips += 1
                stack.extend(((a, d), (d, b), (b, c), (c, a)))
        return flips

    # -- deletion (old coordinates) ------------------------------------------------------
    def _delete(self, v: int) -> list[tuple[int, int]]:
        """Remove v; re-triangulate its hole. Returns the new triangles' edges."""
        link = self._star(v)
        k = len(link)
        for i in range(k):
            self._remove(v, link[i], link[(i + 1) % k])
        new: list[tuple[int, int, int]] = []
        G = self.G
        if G in link:
            g = link.index(G)
            chain = link[g + 1:] + link[:g]
            stack = [chain[0]]
            for c in chain[1:]:
                while len(stack) >= 2 and self._orient(stack[-2], stack[-1], c) > 0:
                    new.append((stack[-2], stack[-1], c))
                    stack.pop()
                stack.append(c)
            new += [(stack[i], stack[i + 1], G) for i in range(len(stack) - 1)]
        else:
            poly = list(link)
            while len(poly) > 3:
                for i in range(len(poly)):
                    a, b, c = poly[i - 1], poly[i], poly[(i + 1) % len(poly)]
                    if self._orient(a, b, c) > 0 and not any(
                            self._orient(a, b, q) >= 0 and self._orient(b, c, q) >= 0
                            and self._orient(c, a, q) >= 0
                            for q in poly if q not in (a, b, c)):
                        new.append((a, b, c))
                        poly.pop(i)
                        break
                else:
                    raise _Degenerate("hole without an ear")
            new.append((poly[0], poly[1], poly[2]))
        for t in new:
            self._add(*t)
        if all(G in t for t in new) and not any(
                G not in (a, b, c) for (a, b), c in self.apex.items()):
            # every remaining generator is collinear: no triangle is left to flip or to
            # insert into (the ghost triangles alone do not describe a line's two sides)
            raise _Degenerate("the remaining generators are collinear")
        return [e for a, b, c in new for e in ((a, b), (b, c), (c, a))]

    # -- insertion (Bowyer-Watson with the ghost vertex) -----------------------------------
    def _locate(self, p: int, hint: int) -> tuple[int, int, int]:
        ap, G = self.apex, self.G
        a = hint
        b = self.out[a]
        if (a, b) not in ap:
            a, b = next(iter(ap))
        for _ in range(4 * len(ap) + 10):
            c = ap[(a, b)]
            tri = (a, b, c)
            if G in tri:
                i = tri.index(G)
                s, t = tri[(i + 1) % 3], tri[(i + 2) % 3]
                if self._orient(s, t, p) > 0:
                    return (s, t, G)
                a, b = t, s
                continue
            edges = [(a, b), (b, c), (c, a)]
            self._rng.shuffle(edges)
            for s, t in edges:
                if self._orient(s, t, p) < 0:
                    a, b = t, s
                    break
            else:
                for q in tri:
                    if self.x[q] == self.x[p] and self.y[q] == self.y[p]:
                        raise ValueError(f"coincident generators {q} and {p}")
                return tri
        raise _Degenerate("point location did not terminate")

    def _insert(self, p: int, hint: int) -> int:
        ap = self.apex
        first = self._locate(p, hint)
        cavity = {first[0:2]: first}
        todo = [first]
        boundary = []
        while todo:
            a, b, c = todo.pop()
            for s, t in ((a, b), (b, c), (c, a)):
                r = ap[(t, s)]
                nb = (t, s, r)
                if (t, s) in cavity or (s, r) in cavity or (r, t) in cavity:
                    continue
                if self._in_circle(t, s, r, p):
                    cavity[(t, s)] = nb
                    todo.append(nb)
                else:
                    boundary.append((s, t))
        for tri in cavity.values():
            self._remove(*tri)
        for s, t in boundary:
            self._add(s, t, p)
        return len(cavity)

    # -- Algorithm 1 -----------------------------------------------------------------------
    def update(self, new_points: ArrayLike) -> UpdateStats:
        """DT_{k-1} -> DT_k for the generators' new positions (Algorithm 1)."""
        P_new = np.asarray(new_points, dtype=float)
        if P_new.shape != self.P.shape:
            raise ValueError(f"expected {self.P.shape} positions, got {P_new.shape}")
        moving = np.flatnonzero(np.any(P_new != self.P, axis=1)).tolist()
        if not moving:
            return UpdateStats(0, 0, 0, 0)
        if len(moving) * len(P_new) <= 2_000_000:
            same = np.all(P_new[moving][:, None, :] == P_new[None, :, :], axis=-1)
            clash: bool | np.bool_ = np.count_nonzero(same) > len(moving)
        else:
            clash = len(np.unique(P_new, axis=0)) != len(P_new)
        if clash:
            raise ValueError("coincident generators: the Delaunay triangulation needs "
                             "distinct points")
        try:
            return self._update(P_new, moving)
        except _Degenerate:
            try:
                self._build(P_new)
            except ValueError:
                self._build(self.P)      # the failed step leaves DT_{k-1} as it was
                raise
            return UpdateStats(len(moving), 0, 0, 0, rebuilt=True)

    def _update(self, P_new: NDArray[np.float64], moving: list[int]) -> UpdateStats:
        G = self.G
        xo, yo = self.x, self.y
        xn, yn = list(xo), list(yo)
        for i in moving:
            xn[i], yn[i] = float(P_new[i, 0]), float(P_new[i, 1])
        is_moving = set(moving)
        removed: list[int] = []
        gone: set[int] = set()
        new_edges: list[tuple[int, int]] = []
        work = list(moving)
        checks = 0
        while work:
            m = work.pop()
            if m in gone:
                continue
            link = self._star(m)
            # certificates under the new coordinates
            self.x, self.y = xn, yn
            ok = True
            k = len(link)
            for i in range(k):
                a, b = link[i], link[(i + 1) % k]
                checks += 1
                if a != G and b != G and self._orient(m, a, b) <= 0:
                    ok = False
                    break
            if ok and G in link:
                g = link.index(G)
                w1, wk = link[(g + 1) % k], link[g - 1]
                prev, nxt = self.apex[(w1, G)], self.apex[(G, wk)]
                checks += 3
                ok = (self._orient(w1, m, wk) < 0 and self._orient(prev, w1, m) < 0
                      and self._orient(m, wk, nxt) < 0)
            self.x, self.y = xo, yo
            if ok:
                continue
            if self.n - len(gone) <= 3:
                raise _Degenerate("too few generators left")
            new_edges += self._delete(m)
            gone.add(m)
            removed.append(m)
            work.extend(q for q in link if q in is_moving and q not in gone)
        # step 3: flip to Delaunay under P_k
        self.x, self.y = xn, yn
        stack = list(new_edges)
        for m in moving:
            if m not in gone:
                link = self._star(m)
                stack += [(m, q) for q in link]
                stack += [(link[i], link[(i + 1) % len(link)]) for i in range(len(link))]
        flips = self._lawson(stack)
        # step 4: re-insert
        hint = next(v for v in range(self.n) if v not in gone)
        for v in removed:
            flips += self._insert(v, hint)
            hint = v
        self.P = P_new.copy()
        return UpdateStats(len(moving), len(removed), flips, checks)

    # -- queries ---------------------------------------------------------------------------
    @property
    def points(self) -> NDArray[np.float64]:
        return self.P.copy()

    def triangles(self) -> NDArray[np.intp]:
        """Real triangles (t, 3), CCW, each listed once."""
        G = self.G
        tris = {tuple(sorted(((a, b, c), (b, c, a), (c, a, b)))[0])
                for (a, b), c in self.apex.items() if G not in (a, b, c)}
        return np.array(sorted(tris), dtype=np.intp).reshape(-1, 3)

    def neighbours(self, i: int) -> NDArray[np.intp]:
        """Delaunay neighbours of generator i (its Voronoi cell's bisectors)."""
        return np.array([q for q in self._star(i) if q != self.G], dtype=np.intp)

    def neighbour_lists(self) -> list[NDArray[np.intp]]:
        return [self.neighbours(i) for i in range(self.n)]

    def is_delaunay(self) -> bool:
        """Every real triangle CCW and every edge locally Delaunay (full O(n) check)."""
        G = self.G
        for (a, b), c in self.apex.items():
            if G not in (a, b, c) and self._orient(a, b, c) <= 0:
                return False
            d = self.apex[(b, a)]
            if d != G and self._in_circle(a, b, c, d):
                return False
        return True


def triangle_set(triangles: ArrayLike) -> set[frozenset[int]]:
    """Triangles as a set of vertex sets, for comparing triangulations."""
    return {frozenset(t) for t in np.asarray(triangles).tolist()}


def scipy_triangle_set(points: ArrayLike) -> set[frozenset[int]]:
    """The Delaunay triangulation rebuilt from scratch by scipy (Qhull)."""
    return triangle_set(Delaunay(np.asarray(points, dtype=float)).simplices)
