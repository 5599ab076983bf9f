"""A* over the corners of the configuration space as arcs: the exact shortest path keeping a margin.

A search state is a corner's arc with the sense of travel and the progress where the path met it (the
start is a state of radius zero). Its candidate successors are the tangents that leave the arc at a later
progress, within the free part of the arc the state is on, towards every other corner's arc in either
sense and towards the goal; their key is the cost so far, the arc, the tangent and a lower bound of
the rest: the straight line to the goal, or, once a queue reaches the tangent, the distance round a few
chords of the nearest obstacles (``planner.barriers``, a consistent heuristic; a tangent whose bound
is larger waits in the heap under it). As in ``planner.search``, candidates are tested for clearance
lazily in key order, in growing batches. A new arrival on an arc is dropped when an earlier one on the
same free part reaches it by hugging the arc at no more cost (it dominates); otherwise it becomes a
state of its own, which leaves only before the next earlier arrival that is no dearer from there on
(that one offers the rest already). So the search is A* on the graph of tangent points, and exact.

The clearance test of a tangent: its distance to every active edge is at least the margin (less the
tolerance), and it crosses no seal. A tangent whose corner-to-corner line is hidden by a nearby convex
obstacle is blocked (every point of the tangent lies within the margin of that line), which the
shadow envelope of the convex obstacles near the state's corner (``Active.envelope``, made once per
corner) rules out before any edge is tested: on a large map, where a state faces thousands of corners,
before their tangents are computed (which spares most of that arithmetic); on a small one after the
tangents' own tests, which leave a few.

The whole search runs compiled, as one generator (``_steps``): a state costs a few microseconds of
bookkeeping, against tens in Python, and it comes back to Python only for what lives there (a corner's
free arc, its chunks by distance, the memo, the barriers), a few times per settled state.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner import barriers
from planner.arcs import ANGLE_TOL, Seals, ends_apart, normal_angle
from planner.barriers import goal_barriers, via
from planner.jit import compiled
from planner.memo import MemoView, answer
from planner.visibility import Active, box_distance, envelope_pieces, hidden_ends

FIRST_BATCH = 32  # a queue's first clearance batch: one call for 32 costs little more than for 8
MAX_BATCH = 64
ARRIVING_AFTER = 64  # facing corners beyond which their senses are sorted out before the tangents
BARRIERS_AFTER = 8  # settled states before the keys take the barriers' bound (planner.barriers)
# a state's tangents above which they are checked against the shadows of nearby obstacles; fewer are
# left to the clearance test, which a state takes in order and seldom takes all of
SHADOWS_AFTER = 8
EARLY_SHADOWS = 256  # facing corners above which the shadows come before the tangents
FACING_SLACK = 1e-6  # radians a corner may lie beyond the angle its tangents can leave at
CASTERS = 96  # nearest chunks whose convex obstacles cast the shadow envelope of a state's corner
# active chunks up to which the search sorts them by distance itself; numpy's sort is faster on more
SORT_UPTO = 512
UNKNOWN, CLEAR, BLOCKED = -1, 0, 1


@dataclass(frozen=True, slots=True)
class Turn:
    """Where a path hugs a corner's arc: its centre, the normal's direction where it meets the arc
    and the signed angle it turns (negative clockwise), in radians."""

    centre: tuple[float, float]
    start_angle: float
    sweep: float
    vertex: int  # scene vertex id of the corner


@dataclass(frozen=True, slots=True)
class ArcPath:
    """A shortest path keeping the margin: straight legs between ``points`` (start, then the tangent
    points where each turn begins and ends, then the goal) and the ``turns`` between them."""

    points: tuple[tuple[float, float], ...]
    turns: tuple[Turn, ...]
    length: float


def arc_key(vertex: int, sense: int) -> int:
    """The memo key of a corner's arc travelled in one sense."""
    return 2 * vertex + (sense > 0)


def arc_keys(nodes: np.ndarray) -> np.ndarray:
    """Every memo key of the corners ``nodes``, sorted."""
    return np.sort(np.concatenate([2 * nodes, 2 * nodes + 1]))


@compiled
def arriving(centre, corners, theta_in, theta_out, phi, radius):
    """Masks of the ``corners`` whose arc (radius ``radius``, normals from theta_in clockwise over phi to
    theta_out) a common tangent from a circle of radius at most ``radius`` round ``centre`` can meet,
    travelling with the ring (sense +1) and against it (sense -1).

    The tangent's direction is within asin(2r / distance) of the centre-to-centre direction, so its
    normal at the target (left of it with the ring, right against) is within as much of the normal
    that direction gives; that normal must lie on the target's arc.
    """
    count = len(corners)
    plus = np.empty(count, np.bool_)
    minus = np.empty(count, np.bool_)
    for i in range(count):
        dx, dy = corners[i, 0] - centre[0], corners[i, 1] - centre[1]
        left = math.atan2(dx, -dy)  # the direction of left(centre to corner)
        slack = math.asin(min(1.0, 2.0 * radius / max(math.hypot(dx, dy), 1e-300))) + 1e-6
        top = phi[i] + slack
        wide = top >= math.pi
        with_ring = (theta_in[i] - left + math.pi) % (2.0 * math.pi) - math.pi
        against = (left - theta_out[i]) % (2.0 * math.pi) - math.pi  # the normal is right(d), at left + pi
        plus[i] = (with_ring >= -slack and with_ring <= top) or wide
        minus[i] = (against >= -slack and against <= top) or wide
    return plus, minus


@compiled
def _facing(xs, ys, cx, cy, s, mid, half, radius):
    """The corners (xs, ys) whose tangent from the arc round (cx, cy) in sense ``s`` can leave within the
    progress whose normals lie within ``half`` of the direction ``mid``: the normal towards a corner
    turns by at most asin(2r / distance) to become the tangent's normal.

    That normal, s * left(d) for d the centre-to-centre vector, lies within half + asin(2r / |d|) of
    the middle normal; the cosine of that angle times |d| is cos(half) sqrt(|d|^2 - 4r^2) - 2r
    sin(half), so the test needs no angles per corner (and keeps a corner FACING_SLACK radians beyond,
    as well as every corner within 2r).
    """
    ids = np.empty(len(xs), np.intp)
    sin_mid, cos_mid = math.sin(mid), math.cos(mid)
    cos_half, sin_half = math.cos(half), math.sin(half)
    four = 4.0 * radius * radius
    m = 0
    for i in range(len(xs)):
        dx, dy = xs[i] - cx, ys[i] - cy
        along = s * (dx * sin_mid - dy * cos_mid)  # s * left(d) . the middle normal
        root = math.sqrt(max(dx * dx + dy * dy - four, 0.0))
        least = cos_half * root - 2.0 * radius * sin_half - FACING_SLACK * (root + 2.0 * radius)
        if along >= least or root == 0.0:
            ids[m] = i
            m += 1
    return ids[:m]


@compiled
def _leaving(chunk_order, own, casters, chunk_x, chunk_y, chunk_whole, chunk_entity, corner_x, corner_y,
             theta_in, theta_out, pos, n_in, n_out, phi, nodes, first_a, first_g, first_hi, node, s, a, hi, g,
             radius, tol, gx, gy, arriving_after, early_shadows, shadows_after, breaks, far,
             known):  # fmt: skip
    """The tangents a state (``node``'s arc in sense s, met at progress a at cost g, left no later than
    hi) queues, in key order (``_tangents``): to the corners it faces (``_facing``; every corner from the
    start) and to the goal, less those hidden by the shadows of the convex obstacles among the
    ``casters`` chunks nearest the state's corner (``chunk_order``; ``own`` is its entity, -1 for the
    start): for more than ``early_shadows`` facing corners they are dropped before any tangent is
    computed, else the tangents' targets are, if more than ``shadows_after``.

    The shadow envelope of the corner is ``breaks``, ``far`` if ``known``, else built when needed.
    Returns the tangents' columns, the envelope and whether it was built here.
    """
    n = len(phi)
    cux, cuy = pos[node, 0], pos[node, 1]
    if node < n:  # a tangent leaves within [a, hi] of the arc: its normal is within half that of the middle
        mid = theta_in[node] - (a + hi) / 2.0 if s > 0 else theta_out[node] + (a + hi) / 2.0
        near = _facing(corner_x, corner_y, cux, cuy, s, mid, (hi - a) / 2.0, radius)
    else:
        near = np.arange(n)
    early = len(near) > early_shadows
    measure = np.empty(0)  # hidden_ends measures the ends' distances
    built = False
    if early:
        if not known:
            breaks, far = envelope_pieces(chunk_x, chunk_y, chunk_order[:casters], chunk_whole, chunk_entity,
                                          own, cux, cuy, tol)  # fmt: skip
            built = True
        near = near[~hidden_ends(breaks, far, cux, cuy, pos, near, measure)]
    ints, floats = _tangents(near, theta_in, theta_out, pos, n_in, n_out, phi, nodes, first_a, first_g,
                             first_hi, node, s, a, hi, g, radius, tol, gx, gy, arriving_after)  # fmt: skip
    if early or len(ints) <= shadows_after:
        return ints, floats, breaks, far, built
    if not known:
        breaks, far = envelope_pieces(chunk_x, chunk_y, chunk_order[:casters], chunk_whole, chunk_entity, own,
                                      cux, cuy, tol)  # fmt: skip
        built = True
    keep = np.nonzero(~hidden_ends(breaks, far, cux, cuy, pos, ints[:, 0], measure))[0]
    return ints[keep], floats[keep], breaks, far, built


@compiled
def _tangents(near, theta_in, theta_out, pos, n_in, n_out, phi, nodes, first_a, first_g, first_hi, node, s,
              a, hi, g, radius, tol, gx, gy, arriving_after):  # fmt: skip
    """The tangents from a state to the corners ``near``, in either sense (more than ``arriving_after``
    corners have their senses sorted out first, ``arriving``), then to the goal (pos[len(phi) + 1]).

    A directed common tangent of the circles (c, r_u) and (c', r_v) (signed radii, +r with the ring)
    has direction u = (l d + w left(d)) / |d|^2, for d = c' - c, w = r_v - r_u and l^2 = |d|^2 - w^2;
    its points are c + r left(u). It is kept if it leaves within [a, hi] (ANGLE_TOL either side, on a
    corner's arc), meets the target's arc within [0, phi] (as much) and no first arrival on the same
    free part of the target's arc reaches its arrival hugging the arc at no more cost (plus ``tol``).
    Returns per tangent, sorted by key (stable), the columns ints (target, sense, memo key: ``arc_key``
    of ``nodes``' vertex or -1 for the goal, clearance UNKNOWN) and floats (arrival and leave progress,
    cost, key = cost + the straight line to (gx, gy), both tangent points, the barrier key NaN).
    """
    n = len(phi)
    on_arc = node < n
    cux, cuy = pos[node, 0], pos[node, 1]
    senses = len(near) > arriving_after
    plus = minus = np.ones(0, np.bool_)
    if senses:
        plus, minus = arriving(pos[node], pos[near], theta_in[near], theta_out[near], phi[near], radius)
    size = 2 * len(near) + 1
    ints = np.empty((size, 4), np.intp)
    floats = np.empty((size, 9))
    keys = np.empty(size)
    ru = s * radius
    ix = iy = ox = oy = 0.0
    if on_arc:
        ix, iy, ox, oy = n_in[node, 0], n_in[node, 1], n_out[node, 0], n_out[node, 1]
    m = 0
    for c in range(size):
        if c == size - 1:
            t, sv, slot = n + 1, 0.0, 2 * n
        else:
            i = c % len(near)
            if senses and not (plus[i] if c < len(near) else minus[i]):
                continue
            t = near[i]
            sv, slot = (1.0, t) if c < len(near) else (-1.0, t + n)
        if t == node:
            continue
        rv = sv * radius
        cvx, cvy = pos[t, 0], pos[t, 1]
        dx, dy = cvx - cux, cvy - cuy
        w = rv - ru
        dd = dx * dx + dy * dy
        l2 = dd - w * w
        if not (l2 > 0.0 and dd > 0.0):
            continue
        length = math.sqrt(l2)
        ux = (length * dx - w * dy) / dd
        uy = (length * dy + w * dx) / dd
        out = 0.0
        if on_arc:  # leave within the free part of this arc, no earlier than the arrival
            nux, nuy = -s * uy, s * ux
            if s > 0:
                pu = math.atan2(nux * iy - nuy * ix, nux * ix + nuy * iy)
            else:
                pu = math.atan2(ox * nuy - oy * nux, ox * nux + oy * nuy)
            if not (pu >= a - ANGLE_TOL and pu <= hi + ANGLE_TOL):
                continue
            out = min(max(pu, a), max(hi, a))
        at = 0.0
        if t < n:  # arrive within the target's arc
            nvx, nvy = sv * -uy, sv * ux
            if sv > 0:
                pv = math.atan2(nvx * n_in[t, 1] - nvy * n_in[t, 0], nvx * n_in[t, 0] + nvy * n_in[t, 1])
            else:
                pv = math.atan2(n_out[t, 0] * nvy - n_out[t, 1] * nvx, n_out[t, 0] * nvx + n_out[t, 1] * nvy)
            if not (pv >= -ANGLE_TOL and pv <= phi[t] + ANGLE_TOL):
                continue
            at = min(max(pv, 0.0), phi[t])
        total = g + radius * (out - a) + length
        if t < n:  # dominated by the first arrival on the same free part of the target's arc
            fa = first_a[slot]
            if (
                fa <= at + ANGLE_TOL
                and at <= first_hi[slot] + ANGLE_TOL
                and first_g[slot] + radius * max(at - fa, 0.0) <= total + tol
            ):
                continue
        ints[m, 0], ints[m, 1], ints[m, 3] = t, int(sv), UNKNOWN
        ints[m, 2] = 2 * nodes[t] + (sv > 0) if t < n else -1
        fl = floats[m]
        fl[0], fl[1], fl[2] = at, out, total
        fl[4], fl[5], fl[6], fl[7] = cux + ru * -uy, cuy + ru * ux, cvx + rv * -uy, cvy + rv * ux
        fl[3] = keys[m] = total + math.hypot(fl[6] - gx, fl[7] - gy)
        fl[8] = np.nan
        m += 1
    order = np.argsort(keys[:m], kind="mergesort")
    return ints[order], floats[order]


@compiled
def _clear(tu, tv, todo, cx, cy, radius, tol, seals, chunk_order, chunk_dist, chunk_box, chunk_start,
           chunk_stop, vertex, nxt, vertex_entity):  # fmt: skip
    """CLEAR or BLOCKED for each tangent tu[k] -> tv[k], k in ``todo`` (all within ``radius`` of (cx, cy)),
    and for each one that an edge blocks, that edge's entity (else -1).

    A tangent is blocked if it crosses or touches (within ``tol``) one of the ``seals``, or if it comes
    closer than ``radius - tol`` to an edge of the chunks ``chunk_order`` (at box distances
    ``chunk_dist`` from the centre, ascending) within its reach: none beyond its far end's distance
    + 2 radius + tol can. Chunks are met nearest first, and a tangent stops at its first blocking edge.
    An (edge, tangent) pair is measured only when neither lies wholly beyond the limit on one side of
    the other's line and they do not properly cross (four orientation tests settle those); a chunk's
    edges only when its box is within radius + tol of the tangent's and of its line, within radius +
    2 tol (a long diagonal tangent's box holds many chunks far from it).
    """
    status = np.full(len(todo), CLEAR, np.int8)
    blocker = np.full(len(todo), -1, np.intp)
    limit = radius - tol
    grow = radius + tol
    for k in range(len(todo)):
        ax, ay, bx, by = tu[todo[k], 0], tu[todo[k], 1], tv[todo[k], 0], tv[todo[k], 1]
        ux, uy = bx - ax, by - ay
        length = math.hypot(ux, uy)
        band_ab = tol * length
        for j in range(len(seals)):
            px, py, qx, qy = seals[j, 0, 0], seals[j, 0, 1], seals[j, 1, 0], seals[j, 1, 1]
            o1 = ux * (py - ay) - uy * (px - ax)
            o2 = ux * (qy - ay) - uy * (qx - ax)
            vx, vy = qx - px, qy - py
            o3 = vx * (ay - py) - vy * (ax - px)
            o4 = vx * (by - py) - vy * (bx - px)
            band_pq = tol * math.hypot(vx, vy)
            ab = min(o1, o2) <= band_ab and max(o1, o2) >= -band_ab
            if ab and min(o3, o4) <= band_pq and max(o3, o4) >= -band_pq:
                status[k] = BLOCKED
                break
        reach = math.hypot(bx - cx, by - cy) + 2.0 * radius + tol
        lo_x, hi_x = min(ax, bx) - grow, max(ax, bx) + grow
        lo_y, hi_y = min(ay, by) - grow, max(ay, by) + grow
        band_u = limit * length
        side = (grow + tol) * length
        j = 0
        while status[k] == CLEAR and j < len(chunk_order) and chunk_dist[j] <= reach:
            c = chunk_order[j]
            j += 1
            x0, y0, x1, y1 = chunk_box[c, 0], chunk_box[c, 1], chunk_box[c, 2], chunk_box[c, 3]
            if x0 > hi_x or y0 > hi_y or x1 < lo_x or y1 < lo_y:
                continue
            # the cross product with the tangent, linear over the box, is largest and least at corners
            most = ux * ((y1 if ux > 0.0 else y0) - ay) - uy * ((x1 if uy < 0.0 else x0) - ax)
            least = ux * ((y0 if ux > 0.0 else y1) - ay) - uy * ((x0 if uy < 0.0 else x1) - ax)
            if least > side or most < -side:
                continue
            for e in range(chunk_start[c], chunk_stop[c]):
                px, py, qx, qy = vertex[e, 0], vertex[e, 1], nxt[e, 0], nxt[e, 1]
                o1 = ux * (py - ay) - uy * (px - ax)
                o2 = ux * (qy - ay) - uy * (qx - ax)
                if (o1 > band_u and o2 > band_u) or (o1 < -band_u and o2 < -band_u):
                    continue
                vx, vy = qx - px, qy - py
                o3 = vx * (ay - py) - vy * (ax - px)
                o4 = vx * (by - py) - vy * (bx - px)
                band_v = limit * math.hypot(vx, vy)
                if (o3 > band_v and o4 > band_v) or (o3 < -band_v and o4 < -band_v):
                    continue
                crossing = o1 * o2 < 0.0 and o3 * o4 < 0.0
                if crossing or ends_apart(ax, ay, bx, by, px, py, qx, qy, limit) < limit:
                    status[k] = BLOCKED
                    blocker[k] = vertex_entity[e]
                    break
    return status, blocker


@compiled
def _clear_batch(ints, floats, k, batch, cx, cy, radius, tol, seals, chunk_order, chunk_dist, chunk_box,
                 chunk_start, chunk_stop, vertex, nxt, vertex_entity):  # fmt: skip
    """``_clear`` for the tangents of a queue (``_leaving``'s columns) from row k on, ``batch`` rows, whose
    clearance is UNKNOWN; their statuses are written into the queue. Returns the rows tested, their
    statuses and blockers."""
    stop = min(k + batch, len(ints))
    idx = np.empty(stop - k, np.intp)
    m = 0
    for row in range(k, stop):
        if ints[row, 3] == UNKNOWN:
            idx[m] = row
            m += 1
    idx = idx[:m]
    status, blocker = _clear(floats[:, 4:6], floats[:, 6:8], idx, cx, cy, radius, tol, seals, chunk_order,
                             chunk_dist, chunk_box, chunk_start, chunk_stop, vertex, nxt,
                             vertex_entity)  # fmt: skip
    for j in range(m):
        ints[idx[j], 3] = status[j]
    return idx, status, blocker


@compiled
def _bounded(floats, k, batch, ends, p, q, to_goal):
    """The barrier keys (column 8) of a queue's tangents from row k on, ``batch`` rows: the larger of the
    straight-line key and the cost plus the barriers' bound from the tangent's end (``via``)."""
    stop = min(k + batch, len(floats))
    bound = via(floats[k:stop, 6:8], ends, p, q, to_goal)
    for row in range(k, stop):
        floats[row, 8] = max(floats[row, 3], floats[row, 2] + bound[row - k])


# what the search asks of its caller (``_steps`` yields it; the request's fields are in ``ask``)
NODE, MEMO, STORE, BOUND, TURN, ARRIVED, NO_PATH = range(7)


@compiled
def _grown(arr, size):
    """``arr`` if it holds ``size`` rows (items, for 1-D), else a copy with twice as many or more."""
    if size <= len(arr):
        return arr
    # numba takes a tuple concatenation, not a starred tuple
    out = np.empty((max(size, 2 * len(arr)),) + arr.shape[1:], arr.dtype)  # noqa: RUF005
    out[: len(arr)] = arr
    return out


@compiled
def _push(heap, tie, size, key, queue, index):
    """Push (key, tie, queue, index) on the binary heap ``heap`` (rows, ``size`` in use; ordered by key,
    then tie, which is unique); returns the heap (grown if need be), its size and the next tie."""
    heap = _grown(heap, size + 1)
    i = size
    while i > 0:
        up = (i - 1) // 2
        if heap[up, 0] < key or (heap[up, 0] == key and heap[up, 1] < tie):
            break
        heap[i] = heap[up]
        i = up
    heap[i, 0], heap[i, 1], heap[i, 2], heap[i, 3] = key, tie, queue, index
    return heap, size + 1, tie + 1


@compiled
def _pop(heap, size):
    """Remove the least row of the heap (``size`` rows in use) into row ``size - 1``, out of use."""
    last = heap[size - 1].copy()
    top = heap[0].copy()
    size -= 1
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and (
            heap[child + 1, 0] < heap[child, 0]
            or (heap[child + 1, 0] == heap[child, 0] and heap[child + 1, 1] < heap[child, 1])
        ):
            child += 1
        if last[0] < heap[child, 0] or (last[0] == heap[child, 0] and last[1] < heap[child, 1]):
            break
        heap[i] = heap[child]
        i = child
    if size > 0:
        heap[i] = last
    heap[size] = top


@compiled
def _dominated(head, link, arr_a, arr_g, arr_hi, slot, a, g, radius, tol):
    """Whether an earlier arrival in ``slot`` (a corner's arc in one sense; its states linked from
    head[slot] through ``link``) reaches progress a on the same free part hugging the arc at cost <= g."""
    j = head[slot]
    while j >= 0:
        a1 = arr_a[j]
        on_part = a1 <= a + ANGLE_TOL and a <= arr_hi[j] + ANGLE_TOL
        if on_part and arr_g[j] + radius * max(a - a1, 0.0) <= g + tol:
            return True
        j = link[j]
    return False


@compiled
def _until(head, link, arr_a, arr_g, arr_hi, slot, a, g, hi, radius, tol):
    """The last progress worth leaving a new state from: where an earlier arrival further along the same
    free part reaches the arc at no more cost, everything it offers from there on it offers already."""
    last = hi
    j = head[slot]
    while j >= 0:
        a1 = arr_a[j]
        further = a < a1 and a1 <= hi + ANGLE_TOL and arr_hi[j] == hi
        if further and arr_g[j] - radius * a1 <= g - radius * a + tol:
            last = min(last, a1)
        j = link[j]
    return last


@compiled
def _steps(pos, corner_x, corner_y, n_in, n_out, theta_in, theta_out, phi, nodes, own, whole, known, radius,
           tol, gx, gy, live, chunk_x, chunk_y, chunk_whole, chunk_entity, chunk_box, chunk_start, chunk_stop,
           vertex, nxt, vertex_entity, settings, ask, reply, box_order, box_dist, m_rows, m_pts, m_status,
           m_blocker, b_p, b_q, b_ends, b_to):  # fmt: skip
    """The A* of ``shortest_arc_path`` as a generator: it yields what it needs from its caller, who
    answers in the shared arrays before asking for the next step.

    NODE: a state on node ask[0] in sense ask[1], met at progress reply[2], is settled: the caller puts
    its free part (lo, hi) in reply[0:2] (unless ``whole``: the node's arc is free whole) and, when
    ask[2], the node's chunks by distance in box_order / box_dist (the search sorts up to SORT_UPTO
    chunks itself). ``known``: per slot (node, or node + n against the ring), whether the memo keeps
    the row of that arc. MEMO: the memo answers (m_status) for the m = ask[2] tangents from node
    ask[0] (its chunks by distance in box_order / box_dist), row ask[1], to the memo keys m_rows, points
    m_pts. STORE: those the search tested
    (m_status, m_blocker) are kept. BOUND: the barriers (ask[0] chords) are put in b_p, b_q, b_ends,
    b_to. TURN: a turn of the path (reply: node, sense, arrival, leave, arrival point, exit point).
    ARRIVED: the goal, at cost reply[0]; NO_PATH: none.

    ``settings``: CASTERS, ARRIVING_AFTER, EARLY_SHADOWS, SHADOWS_AFTER, BARRIERS_AFTER, FIRST_BATCH,
    MAX_BATCH, SORT_UPTO and whether the memo keeps what this search tests.
    """
    n = len(phi)
    casters, arriving_after, early_shadows, shadows_after = settings[0], settings[1], settings[2], settings[3]
    barriers_after, first_batch, max_batch, sort_upto = settings[4], settings[5], settings[6], settings[7]
    keeping = settings[8]
    chunks = len(chunk_box)
    # the first arrival on each corner's arc with the ring, then against it (slots c and c + n); the last
    # slot stands for the goal, never settled
    first_a = np.full(2 * n + 1, np.nan)
    first_g = np.full(2 * n + 1, np.nan)
    first_hi = np.full(2 * n + 1, np.nan)
    head = np.full(2 * n, -1, np.intp)  # the states on each slot, linked through st_link
    node_chunks = np.full(n + 1, -1, np.intp)  # where a node's chunks by distance are kept
    kept_order = np.empty(0, np.intp)
    kept_dist = np.empty(0)
    kept = 0
    env_at = np.full(n + 1, -1, np.intp)  # where a node's shadow envelope is kept, and its pieces
    far_at = np.full(n + 1, -1, np.intp)
    env_size = np.zeros(n + 1, np.intp)
    env_breaks = np.empty(0)
    env_far = np.empty(0)
    env_used = far_used = 0
    # states: node, sense, parent, link | arrival, cost, leave, free part's end, until, arrival tangent
    st_i = np.empty((64, 5), np.intp)
    st_f = np.empty((64, 9))
    states = 0
    # queues: state, first row, rows, batch; rows: the columns of _leaving
    q_i = np.empty((64, 4), np.intp)
    q_rows_i = np.empty((256, 4), np.intp)
    q_rows_f = np.empty((256, 9))
    queues = 0
    rows = 0
    heap = np.empty((64, 4))
    heap_size = 0
    ties = 0
    bounded = False
    chords = 0
    # the state to settle next: the start
    x, sx, parent = n, 0, -1
    arrive = leave = cost = 0.0
    tu_x, tu_y, tv_x, tv_y = pos[n, 0], pos[n, 1], pos[n, 0], pos[n, 1]
    while True:
        # settle (x, sx) and queue its tangents
        state = states
        states += 1
        st_i = _grown(st_i, states)
        st_f = _grown(st_f, states)
        # what arrivals are judged by
        st_link, st_a, st_g, st_hi = st_i[:, 3], st_f[:, 0], st_f[:, 1], st_f[:, 3]
        slot = (x if sx > 0 else x + n) if x < n else -1
        hi = np.inf
        if x < n and whole[x]:  # the free part is the whole arc, if it holds the arrival
            hi = phi[x] if arrive >= -ANGLE_TOL and arrive <= phi[x] + ANGLE_TOL else arrive
        ask[0], ask[1], ask[2] = x, sx, node_chunks[x] < 0 and chunks > sort_upto
        if (x < n and not whole[x]) or ask[2]:
            reply[0], reply[1], reply[2] = 0.0, np.inf, arrive
            yield NODE
            if x < n and not whole[x]:
                hi = reply[1]
        if node_chunks[x] < 0:
            node_chunks[x] = kept
            kept_order = _grown(kept_order, kept + chunks)
            kept_dist = _grown(kept_dist, kept + chunks)
            if ask[2]:
                kept_order[kept : kept + chunks] = box_order
                kept_dist[kept : kept + chunks] = box_dist
            else:
                dist = box_distance(chunk_box, pos[x, 0], pos[x, 1])
                order = np.argsort(dist, kind="mergesort")
                kept_order[kept : kept + chunks] = order
                kept_dist[kept : kept + chunks] = dist[order]
            kept += chunks
        knows = slot >= 0 and known[slot]
        until = hi
        link = -1
        if x < n:
            until = _until(head, st_link, st_a, st_g, st_hi, slot, arrive, cost, hi, radius, tol)
            link = head[slot]
            head[slot] = state
            if np.isnan(first_a[slot]):
                first_a[slot], first_g[slot], first_hi[slot] = arrive, cost, hi
        st_i[state, 0], st_i[state, 1], st_i[state, 2] = x, sx, parent
        st_i[state, 3], st_i[state, 4] = link, knows
        fl = st_f[state]
        fl[0], fl[1], fl[2], fl[3], fl[4] = arrive, cost, leave, hi, until
        fl[5], fl[6], fl[7], fl[8] = tu_x, tu_y, tv_x, tv_y
        order = kept_order[node_chunks[x] : node_chunks[x] + chunks]
        known_env = env_at[x] >= 0  # the envelope of this node's corner, once built
        breaks = env_breaks[env_at[x] : env_at[x] + env_size[x] + 1] if known_env else env_breaks[:0]
        far = env_far[far_at[x] : far_at[x] + env_size[x]] if known_env else env_far[:0]
        ints, floats, breaks, far, built = _leaving(
            order, own[x], casters, chunk_x, chunk_y, chunk_whole, chunk_entity, corner_x, corner_y, theta_in,
            theta_out, pos, n_in, n_out, phi, nodes, first_a, first_g, first_hi, x, float(sx), arrive, until,
            cost, radius, tol, gx, gy, arriving_after, early_shadows, shadows_after, breaks, far, known_env,
        )  # fmt: skip
        if built:  # a node's later states take it from here (its breaks, then its pieces' reach)
            env_at[x], env_size[x] = env_used, len(far)
            env_breaks = _grown(env_breaks, env_used + len(breaks))
            env_breaks[env_used : env_used + len(breaks)] = breaks
            env_used += len(breaks)
            far_at[x] = far_used
            env_far = _grown(env_far, far_used + len(far))
            env_far[far_used : far_used + len(far)] = far
            far_used += len(far)
        if len(ints):
            q_i = _grown(q_i, queues + 1)
            q_rows_i = _grown(q_rows_i, rows + len(ints))
            q_rows_f = _grown(q_rows_f, rows + len(ints))
            q_rows_i[rows : rows + len(ints)] = ints
            q_rows_f[rows : rows + len(ints)] = floats
            q_i[queues, 0], q_i[queues, 1] = state, rows
            q_i[queues, 2], q_i[queues, 3] = len(ints), first_batch
            heap, heap_size, ties = _push(heap, ties, heap_size, floats[0, 3], queues, 0)
            queues += 1
            rows += len(ints)
        # take tangents in key order until one leads to a new state
        found = -1
        qid = 0
        while heap_size > 0 and found < 0:
            _pop(heap, heap_size)
            heap_size -= 1
            qid, k = int(heap[heap_size, 2]), int(heap[heap_size, 3])
            top = heap[0, 0] if heap_size > 0 else np.inf
            state, begin, size = q_i[qid, 0], q_i[qid, 1], q_i[qid, 2]
            ints = q_rows_i[begin : begin + size]
            floats = q_rows_f[begin : begin + size]
            # a queue's walk (index k >= 0) takes its tangents in order of their straight-line keys; a
            # tangent whose barrier key is larger waits in the heap under that key (index -1 - k)
            walk = k >= 0
            k = k if walk else -1 - k
            while True:
                if ints[k, 3] == BLOCKED:  # tested already with an earlier batch: never taken
                    if not walk:
                        break
                    while k < size and ints[k, 3] == BLOCKED:
                        k += 1
                    if k == size:
                        break
                    if floats[k, 3] > top:
                        heap, heap_size, ties = _push(heap, ties, heap_size, floats[k, 3], qid, k)
                        break
                t, st = ints[k, 0], ints[k, 1]
                slot = t if st > 0 else t + n
                fresh = t == n + 1 or not _dominated(
                    head, st_link, st_a, st_g, st_hi, slot, floats[k, 0], floats[k, 2], radius, tol
                )
                if fresh and walk:
                    key = floats[k, 3]
                    if not bounded and states >= barriers_after:
                        yield BOUND
                        bounded = True
                        chords = ask[0]
                    if bounded:
                        # the batch from k (any bounded already get the same again); a short search
                        # keeps the straight-line keys, as the barriers would cost more than they save
                        if math.isnan(floats[k, 8]):
                            _bounded(floats, k, q_i[qid, 3], b_ends[: 2 * chords + 1], b_p[:chords],
                                     b_q[:chords], b_to[: 2 * chords + 1])  # fmt: skip
                        key = floats[k, 8]
                    if key > top:
                        heap, heap_size, ties = _push(heap, ties, heap_size, key, qid, -1 - k)
                        fresh = False
                if fresh and ints[k, 3] == UNKNOWN:
                    node = st_i[state, 0]
                    batch = q_i[qid, 3]
                    q_i[qid, 3] = min(2 * batch, max_batch)
                    order = kept_order[node_chunks[node] : node_chunks[node] + chunks]
                    dist = kept_dist[node_chunks[node] : node_chunks[node] + chunks]
                    row = 2 * nodes[node] + (st_i[state, 1] > 0) if node < n else -1
                    if st_i[state, 4]:  # the memo keeps this row: it answers what it knows
                        m = 0
                        for j in range(k, min(k + batch, size)):
                            if ints[j, 3] == UNKNOWN:
                                m_rows[m] = ints[j, 2]
                                m_pts[m, 0], m_pts[m, 1] = floats[j, 4], floats[j, 5]
                                m_pts[m, 2], m_pts[m, 3] = floats[j, 6], floats[j, 7]
                                m_blocker[m] = j
                                m += 1
                        idx = m_blocker[:m].copy()
                        box_order[:], box_dist[:] = order, dist
                        ask[0], ask[1], ask[2] = node, row, m
                        yield MEMO
                        for j in range(m):
                            ints[idx[j], 3] = m_status[j]
                    else:
                        idx, status, blocker = _clear_batch(
                            ints, floats, k, batch, pos[node, 0], pos[node, 1], radius, tol, live, order,
                            dist, chunk_box, chunk_start, chunk_stop, vertex, nxt, vertex_entity,
                        )  # fmt: skip
                        if keeping and row >= 0:
                            for j in range(len(idx)):
                                m_rows[j], m_status[j], m_blocker[j] = ints[idx[j], 2], status[j], blocker[j]
                            ask[0], ask[1], ask[2] = node, row, len(idx)
                            yield STORE
                if fresh and ints[k, 3] == CLEAR:
                    found = k
                    break
                k += 1
                if k == size or not walk:
                    break
                if floats[k, 3] > top:
                    heap, heap_size, ties = _push(heap, ties, heap_size, floats[k, 3], qid, k)
                    break
        if found < 0:
            yield NO_PATH
            return
        k = found
        if walk and k + 1 < size:
            heap, heap_size, ties = _push(heap, ties, heap_size, floats[k + 1, 3], qid, k + 1)
        x, sx, parent = ints[k, 0], ints[k, 1], state
        arrive, leave, cost = floats[k, 0], floats[k, 1], floats[k, 2]
        tu_x, tu_y, tv_x, tv_y = floats[k, 4], floats[k, 5], floats[k, 6], floats[k, 7]
        if x == n + 1:
            break
    # the path's turns, from the start on: each corner state with where the path leaves its arc
    chain = np.empty(states, np.intp)
    depth = 0
    s_at = parent
    while s_at >= 0:
        chain[depth] = s_at
        depth += 1
        s_at = st_i[s_at, 2]
    out = (leave, tu_x, tu_y)
    exits = np.empty((depth, 3))
    for j in range(depth):
        exits[j, 0], exits[j, 1], exits[j, 2] = out
        fl = st_f[chain[j]]
        out = (fl[2], fl[5], fl[6])
    for j in range(depth - 2, -1, -1):  # the start (last in the chain) has no turn
        fl = st_f[chain[j]]
        reply[0], reply[1], reply[2], reply[3] = st_i[chain[j], 0], st_i[chain[j], 1], fl[0], exits[j, 0]
        reply[4], reply[5], reply[6], reply[7] = fl[7], fl[8], exits[j, 1], exits[j, 2]
        yield TURN
    reply[0] = cost
    yield ARRIVED


def shortest_arc_path(
    active: Active,
    seals: Seals,
    radius: float,
    start: np.ndarray,
    goal: np.ndarray,
    intervals: Callable[[int], np.ndarray],
    memo: MemoView | None = None,
    *,
    whole: np.ndarray,
    frames: tuple[np.ndarray, ...],
) -> ArcPath | None:
    """The shortest path from start to goal keeping ``radius`` from the active geometry, or None.

    ``intervals(vertex_id)`` gives the free parts of a corner's arc in sense +1 progress; ``memo`` keeps
    the clearance of tangents between arcs across searches (keys from ``arc_key``); ``whole`` marks the
    active nodes whose arc is free whole (``intervals`` is not asked about them); ``frames``, their
    corner frames (n_in, n_out, phi, theta_in, theta_out: ``ArcMap.frames``). The search itself
    runs compiled (``_steps``); this answers what it asks.
    """
    scene = active.scene
    nodes = active.nodes
    n = len(nodes)
    pos = np.concatenate([scene.vertex[nodes], start[None, :], goal[None, :]])
    n_in, n_out, phi, theta_in, theta_out = frames
    own = np.append(scene.vertex_entity[nodes], [-1, -1])
    live = seals.segments[active.entity_mask[seals.entities].all(axis=1)]  # the seals among these entities
    tol = active.tol
    keeping = memo is not None and memo.keeping
    settings = np.array([CASTERS, ARRIVING_AFTER, EARLY_SHADOWS, SHADOWS_AFTER, BARRIERS_AFTER, FIRST_BATCH,
                         MAX_BATCH, SORT_UPTO, keeping], np.intp)  # fmt: skip
    rows = np.concatenate([arc_key(nodes, 1), arc_key(nodes, -1)])  # each slot's: with the ring, then against
    known = memo.knows_rows(rows) if memo is not None else np.zeros(2 * n, np.bool_)
    chunks = len(active.chunk_box)
    ask = np.zeros(4, np.intp)
    reply = np.zeros(8)
    box_order, box_dist = np.zeros(chunks, np.intp), np.zeros(chunks)
    m_rows, m_pts = np.zeros(MAX_BATCH, np.intp), np.zeros((MAX_BATCH, 4))
    m_status, m_blocker = np.zeros(MAX_BATCH, np.int8), np.zeros(MAX_BATCH, np.intp)
    most = 2 * barriers.BARRIERS  # goal_barriers takes as many chords seen from the goal as from the start
    b_p, b_q = np.zeros((most, 2)), np.zeros((most, 2))
    b_ends, b_to = np.zeros((2 * most + 1, 2)), np.zeros(2 * most + 1)
    corner_x, corner_y = pos[:n, 0].copy(), pos[:n, 1].copy()
    steps = _steps(
        pos, corner_x, corner_y, n_in, n_out, theta_in, theta_out, phi, nodes, own, whole, known, radius, tol,
        goal[0], goal[1], live, active.chunk_x, active.chunk_y, active.chunk_whole, active.chunk_entity,
        active.chunk_box, active.chunk_start, active.chunk_stop, scene.vertex, scene.next,
        scene.vertex_entity, settings, ask, reply, box_order, box_dist, m_rows, m_pts, m_status, m_blocker,
        b_p, b_q, b_ends, b_to,
    )  # fmt: skip
    points = [start]
    turns = []
    for what in steps:
        if what == NODE:
            node, sense = int(ask[0]), int(ask[1])
            if node < n and not whole[node]:
                parts = intervals(int(nodes[node]))
                reply[0], reply[1] = _span(parts, float(phi[node]), sense, float(reply[2]))
            if ask[2]:
                box_order[:], box_dist[:] = active.chunks_by_distance(pos[node])
        elif what == MEMO:
            _answer(memo, active, live, pos, radius, ask, (box_order, box_dist), m_rows, m_pts, m_status)
        elif what == STORE:
            m = int(ask[2])
            assert memo is not None
            memo.store(int(ask[1]), m_rows[:m].copy(), m_status[:m], m_blocker[:m].copy())
        elif what == BOUND:
            bound = goal_barriers(active, start, goal, radius)
            chords = len(bound.p)
            ask[0] = chords
            b_p[:chords], b_q[:chords] = bound.p, bound.q
            b_ends[: 2 * chords + 1], b_to[: 2 * chords + 1] = bound.ends, bound.to_goal
        elif what == TURN:
            node, sense, a, b = int(reply[0]), int(reply[1]), float(reply[2]), float(reply[3])
            points += [reply[4:6].copy(), reply[6:8].copy()]
            angle = normal_angle(float(theta_in[node]), float(theta_out[node]), sense, a)
            sweep = -(b - a) if sense > 0 else b - a
            turns.append(Turn(tuple(map(float, pos[node])), angle, sweep, int(nodes[node])))
        elif what == ARRIVED:
            points.append(goal)
            return ArcPath(tuple((float(p[0]), float(p[1])) for p in points), tuple(turns), float(reply[0]))
    return None


def _span(parts: np.ndarray, f: float, s: int, a: float) -> tuple[float, float]:
    """The free part (lo, hi) of a corner's arc (turn f, free ``parts`` in sense +1 progress), in the
    progress of sense s, that holds progress a."""
    for lo, hi in parts.tolist():  # a few parts: plain floats are quicker
        if s < 0:
            lo, hi = f - hi, f - lo
        if lo <= a + ANGLE_TOL and hi >= a - ANGLE_TOL:
            return lo, hi
    return a, a


def _answer(memo, active, live, pos, radius, ask, chunks, m_rows, m_pts, m_status) -> None:
    """The MEMO step of ``_steps``: the memo's answers for the tangents in the mailbox, testing the rest
    (``chunks``: the corner's chunks by distance, as the search keeps them)."""
    node, row, m = int(ask[0]), int(ask[1]), int(ask[2])
    scene = active.scene
    chunk_order, chunk_dist = chunks
    pts = m_pts[:m].copy()

    def test(sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _clear(pts[:, 0:2], pts[:, 2:4], sel, pos[node, 0], pos[node, 1], radius, active.tol, live,
                      chunk_order, chunk_dist, active.chunk_box, active.chunk_start, active.chunk_stop,
                      scene.vertex, scene.next, scene.vertex_entity)  # fmt: skip

    m_status[:m] = answer(memo, row, m_rows[:m].copy(), test)
