"""Compiled (numba) loops of ``mas.planner`` and ``mas.forward_model``: the incremental backup of one
(s,a), prioritized sweeping with its priority queue, the model's entry table (count, look-up, merge),
a learning module's whole step (``learn``) and the greedy action.

The expressions and their operation order are those of the pure-Python planner that the tests keep as
the reference (numba's default, no fastmath, allows no reassociation or fused multiply-add), so Q, V and
U are bit-for-bit the same; the queue is a binary heap ordered exactly like heapq's ``(-priority, state)``
tuples, so it pops states in the same order.

Data layout (one array per argument kind: numba's dispatch cost grows with every array argument):

- ``F``, float64, the planner's tables: ``Q`` (S*A, row-major) | ``coef`` (S*A: gamma ** tau / n,
  the weight of one count) | ``V`` (S+1) | ``U`` (S+1) | ``queued`` (S+1: highest priority queued).
- ``I``, int64: ``best`` (S: an argmax of each row) | ``mark`` (S+1, scratch) | ``touched`` (S+1,
  scratch) | ``ctl`` (heap size, backups of the current call).
- ``heap``, float64 [capacity, 2]: (priority, state) rows.
- the model's entry table (one entry per distinct (sa, s') counted): ``ent`` int64 [capacity, 4]
  = (sa, s', next entry of the same sa, next entry of the same s'), ``cnt`` float64 counts,
  ``heads`` int64: first entry per sa (S*A) | last entry per sa (S*A) | first entry per s' (S+1);
  -1 ends a list.  An sa's list is in insertion order (the order its successors are summed in).
- ``stats``, float64 [3, S, A]: the model's n, r_sum, tau_sum.

Signatures are explicit, so each kernel is compiled (or loaded from numba's on-disk cache) once, at
import.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def _before(p1, s1, p2, s2):
    """(p1, s1) pops first: the higher priority, ties to the lower state (heapq's ``(-p, s)`` order)."""
    return p1 > p2 or (p1 == p2 and s1 < s2)


@njit(cache=True)
def _push(heap, size, prio, s):
    """Add (prio, s) to the binary heap of ``size`` rows; returns the new size."""
    i = size
    while i > 0:
        j = (i - 1) >> 1
        if not _before(prio, s, heap[j, 0], heap[j, 1]):
            break
        heap[i, 0], heap[i, 1] = heap[j, 0], heap[j, 1]
        i = j
    heap[i, 0], heap[i, 1] = prio, s
    return size + 1


@njit(cache=True)
def _pop(heap, size):
    """Remove the root; returns (its state, the new size)."""
    top = int(heap[0, 1])
    size -= 1
    if size > 0:
        prio, s = heap[size, 0], heap[size, 1]
        i = 0
        c = 1
        while c < size:
            if c + 1 < size and _before(heap[c + 1, 0], heap[c + 1, 1], heap[c, 0], heap[c, 1]):
                c += 1
            if not _before(heap[c, 0], heap[c, 1], prio, s):
                break
            heap[i, 0], heap[i, 1] = heap[c, 0], heap[c, 1]
            i = c
            c = 2 * i + 1
        heap[i, 0], heap[i, 1] = prio, s
    return top, size


@njit(cache=True)
def _recompute(F, ent, cnt, heads, stats, gamma, sa):
    """Exact backup of one visited (s,a) from U; stores its count weight gamma ** tau / n."""
    S, A = stats.shape[1], stats.shape[2]
    SA = S * A
    uo = 2 * SA + S + 1
    s = sa // A
    a = sa - s * A
    n = stats[0, s, a]
    coef = gamma ** (stats[2, s, a] / n) / n
    F[SA + sa] = coef
    acc = 0.0
    e = heads[sa]
    while e >= 0:
        acc += cnt[e] * F[uo + ent[e, 1]]
        e = ent[e, 2]
    F[sa] = stats[1, s, a] / n + coef * acc


@njit(cache=True)
def _argmax(F, r, A):
    """(max, first argmax) of F[r:r + A] (Python's ``max`` and ``list.index``)."""
    v = F[r]
    bi = 0
    for b in range(1, A):
        if F[r + b] > v:
            v = F[r + b]
            bi = b
    return v, bi


@njit(cache=True)
def _row_max(F, I, S, A, s):
    """V(s) = max_a Q(s,a) and best(s) = its first argmax."""
    v, bi = _argmax(F, s * A, A)
    F[2 * S * A + s] = v
    I[s] = bi
    return v


@njit(cache=True)
def _refresh(F, I, heap, size, S, A, theta, s):
    """V(s) = max_a Q(s,a) (first argmax into best); queue s if its unpropagated change exceeds theta."""
    SA = S * A
    uo, qo = 2 * SA + S + 1, 2 * SA + 2 * S + 2
    v = _row_max(F, I, S, A, s)
    prio = abs(v - F[uo + s])
    if prio > theta and prio > F[qo + s]:
        F[qo + s] = prio
        size = _push(heap, size, prio, s)
    return size


@njit(cache=True)
def _drain(F, I, heap, ent, cnt, heads, S, A, theta, limit):
    """Pop and propagate states until ``limit`` Q-entry backups (the planner's ``sweep``).

    Returns the backups of this call (I's ctl holds them), -1 when the heap needs more room first
    (call again after growing it: it continues where it stopped), or -2 - backups when the queue
    holds more than 4 (S + 1) entries (mostly stale duplicates) and should be rebuilt.
    A popped x adds w * delta to every predecessor Q(p,b) in its entry list; each touched p gets
    V(p) = max Q(p,.) incrementally through ``best`` (a full row max only when the argmax dropped)
    and is queued once, after all of x's entries: the result equals the per-p grouping of the
    Python planner (the row max is order-free and the queue order is total).
    """
    SA = S * A
    vo, uo, qo = 2 * SA, 2 * SA + S + 1, 2 * SA + 2 * S + 2
    mo, to, ctl, xo = S, 2 * S + 1, 3 * S + 2, 2 * SA
    size, done = I[ctl], I[ctl + 1]
    cap = heap.shape[0]
    while True:
        if size + S + 1 > cap:
            I[ctl], I[ctl + 1] = size, done
            return -1
        if size == 0 or done >= limit:
            break
        x, size = _pop(heap, size)
        F[qo + x] = 0.0
        delta = F[vo + x] - F[uo + x]
        if -theta <= delta <= theta:
            continue                          # stale entry: x was propagated since it was queued
        F[uo + x] = F[vo + x]
        done += 1
        nt = 0
        e = heads[xo + x]
        while e >= 0:
            sa = ent[e, 0]
            p = sa // A
            b = sa - p * A
            q = F[sa] + (F[SA + sa] * cnt[e]) * delta
            F[sa] = q
            m = I[mo + p]
            if m == 0:
                I[to + nt] = p
                nt += 1
                m = 1
            if q >= F[vo + p]:
                F[vo + p] = q
                I[p] = b
                m = 1
            elif b == I[p]:
                m = 2                         # the greedy action got worse: full row max below
            I[mo + p] = m
            done += 1
            e = ent[e, 3]
        for i in range(nt):
            p = I[to + i]
            if I[mo + p] == 2:
                _row_max(F, I, S, A, p)
            I[mo + p] = 0
            prio = abs(F[vo + p] - F[uo + p])
            if prio > theta and prio > F[qo + p]:
                F[qo + p] = prio
                size = _push(heap, size, prio, p)
    I[ctl], I[ctl + 1] = size, done
    return -2 - done if size > 4 * (S + 1) else done


_ARGS = "float64[::1], int64[::1], float64[:, ::1], int64[:, ::1], float64[::1], int64[::1], float64[:, :, ::1]"


@njit(f"int64({_ARGS}, float64, float64, int64, int64)", cache=True)
def update(F, I, heap, ent, cnt, heads, stats, gamma, theta, sa, limit):
    """Recompute (s,a), refresh s, then sweep with budget ``limit`` (return value: see ``_drain``)."""
    S, A = stats.shape[1], stats.shape[2]
    ctl = 3 * S + 2
    _recompute(F, ent, cnt, heads, stats, gamma, sa)
    I[ctl] = _refresh(F, I, heap, I[ctl], S, A, theta, sa // A)
    I[ctl + 1] = 0
    return _drain(F, I, heap, ent, cnt, heads, S, A, theta, limit)


@njit(f"int64({_ARGS}, float64, int64)", cache=True)
def sweep(F, I, heap, ent, cnt, heads, stats, theta, limit):
    """Continue a sweep (ctl's backup count is not reset: the caller zeroes it for a new call)."""
    return _drain(F, I, heap, ent, cnt, heads, stats.shape[1], stats.shape[2], theta, limit)


@njit(f"void({_ARGS}, float64, float64, int64[::1])", cache=True)
def recompute(F, I, heap, ent, cnt, heads, stats, gamma, theta, sas):
    """Recompute every (s,a) of ``sas``, then refresh each of their states once (no sweep).

    The heap must have room for one push per distinct state."""
    S, A = stats.shape[1], stats.shape[2]
    mo, ctl = S, 3 * S + 2
    for k in range(sas.shape[0]):
        _recompute(F, ent, cnt, heads, stats, gamma, sas[k])
    size = I[ctl]
    for k in range(sas.shape[0]):
        s = sas[k] // A
        if I[mo + s] == 0:
            I[mo + s] = 1
            size = _refresh(F, I, heap, size, S, A, theta, s)
    for k in range(sas.shape[0]):
        I[mo + sas[k] // A] = 0
    I[ctl] = size


# ------------------------------------------------------------------ the model's entry table
@njit(cache=True)
def _find(ent, heads, sa, x):
    """The entry of (sa, x), or -1: a walk of sa's successor list (a handful of entries in these games)."""
    e = heads[sa]
    while e >= 0:
        if ent[e, 1] == x:
            return e
        e = ent[e, 2]
    return -1


@njit(cache=True)
def _new_entry(ent, cnt, heads, SA, e, sa, x, c):
    """Fill entry e with (sa, x, count c) and append it to sa's list (at the tail) and x's (at the head)."""
    ent[e, 0], ent[e, 1], ent[e, 2] = sa, x, -1
    cnt[e] = c
    if heads[sa] < 0:
        heads[sa] = e
    else:
        ent[heads[SA + sa], 2] = e
    heads[SA + sa] = e
    ent[e, 3] = heads[2 * SA + x]
    heads[2 * SA + x] = e


@njit(cache=True)
def _count(ent, cnt, heads, stats, n_ent, s, a, x, r, tau, w):
    """``ForwardModel.update``: n, r_sum, tau_sum of (s,a) and the count of (s,a,x), all weighted by w.

    Returns the new entry count; the caller guarantees room for one more entry."""
    stats[0, s, a] += w
    stats[1, s, a] += w * r
    stats[2, s, a] += w * tau
    A = stats.shape[2]
    sa = s * A + a
    e = _find(ent, heads, sa, x)
    if e >= 0:
        cnt[e] += w
        return n_ent
    _new_entry(ent, cnt, heads, stats.shape[1] * A, n_ent, sa, x, w)
    return n_ent + 1


_MODEL = "int64[:, ::1], float64[::1], int64[::1], float64[:, :, ::1]"


@njit(f"int64({_MODEL}, int64, int64, int64, int64, float64, float64, float64)", cache=True)
def count(ent, cnt, heads, stats, n_ent, s, a, x, r, tau, w):
    """``_count`` (indices checked by the caller: the kernel does not bounds-check)."""
    return _count(ent, cnt, heads, stats, n_ent, s, a, x, r, tau, w)


@njit(f"UniTuple(int64, 2)({_ARGS}, float64, float64, int64, int64, int64, int64, int64, float64, float64, "
      "float64)", cache=True)
def learn(F, I, heap, ent, cnt, heads, stats, gamma, theta, limit, n_ent, s, a, x, r, tau, w):
    """A learning module's step in one call: ``_count`` then ``update`` of the planner at (s,a).

    Returns (the new entry count, ``update``'s return value)."""
    n_ent = _count(ent, cnt, heads, stats, n_ent, s, a, x, r, tau, w)
    return n_ent, update(F, I, heap, ent, cnt, heads, stats, gamma, theta, s * stats.shape[2] + a, limit)


@njit(f"UniTuple(int64, 4)({_ARGS}, float64, float64, int64, int64, float64[:, ::1], int64)", cache=True)
def learn_rows(F, I, heap, ent, cnt, heads, stats, gamma, theta, limit, n_ent, T, i):
    """``learn`` (weight 1) of rows ``T[i:]`` = (s, a, r, x, tau) in order; the entry table has room for
    all of them. Returns (the new entry count, the next row, the backups of the rows done, the last row's
    ``update`` result if < 0, which ``Planner._finish`` must see before the next row, else 0)."""
    A = stats.shape[2]
    done = 0
    while i < T.shape[0]:
        s, a, x = int(T[i, 0]), int(T[i, 1]), int(T[i, 3])
        n_ent = _count(ent, cnt, heads, stats, n_ent, s, a, x, T[i, 2], T[i, 4], 1.0)
        r = update(F, I, heap, ent, cnt, heads, stats, gamma, theta, s * A + a, limit)
        i += 1
        if r < 0:
            return n_ent, i, done, r
        done += r
    return n_ent, i, done, 0


@njit(f"float64({_MODEL}, float64, float64, float64[:, ::1])", cache=True)
def log_likelihood_rows(ent, cnt, heads, stats, prior_each, prior, T):
    """Sum of log P(x|s,a) over rows (s, a, r, x, tau), in order (``ForwardModel.log_likelihood``)."""
    total = 0.0
    A = stats.shape[2]
    for i in range(T.shape[0]):
        s, a = int(T[i, 0]), int(T[i, 1])
        e = _find(ent, heads, s * A + a, int(T[i, 3]))
        c = 0.0 if e < 0 else cnt[e]
        total += math.log((c + prior_each) / (stats[0, s, a] + prior))
    return total


@njit(f"UniTuple(float64, 2)({_MODEL}, float64, float64, int64, int64, int64)", cache=True)
def prob(ent, cnt, heads, stats, prior_each, prior, s, a, x):
    """(P(x|s,a), the Dirichlet posterior mean, and n(s,a)): ``ForwardModel.prob`` and ``visits``."""
    n = stats[0, s, a]
    e = _find(ent, heads, s * stats.shape[2] + a, x)
    c = 0.0 if e < 0 else cnt[e]
    return (c + prior_each) / (n + prior), n


@njit(f"int64({_MODEL}, int64, int64[::1], int64[::1], float64[::1])", cache=True)
def add_counts(ent, cnt, heads, stats, n_ent, sas, xs, cs):
    """Add count cs[k] to (sas[k], xs[k]) in k order, a new entry (count 0 + cs[k]) for an unseen pair.

    Returns the new entry count; the caller guarantees room for len(sas) more entries."""
    SA = stats.shape[1] * stats.shape[2]
    for k in range(sas.shape[0]):
        e = _find(ent, heads, sas[k], xs[k])
        if e < 0:
            e = n_ent
            _new_entry(ent, cnt, heads, SA, e, sas[k], xs[k], 0.0)
            n_ent += 1
        cnt[e] += cs[k]
    return n_ent


# ------------------------------------------------------------------ acting
@njit("UniTuple(int64, 2)(float64[::1], int64, int64)", cache=True)
def greedy(F, s, A):
    """(first argmax of Q(s, .), how many entries equal the max): Python's ``max``, ``index``, ``count``."""
    r = s * A
    v, best = _argmax(F, r, A)
    ties = 0
    for b in range(A):
        if F[r + b] == v:
            ties += 1
    return best, ties


@njit("int64(float64[::1], int64, int64, int64)", cache=True)
def nth_best(F, s, A, k):
    """The k-th (from 0) action whose Q(s, .) equals the row max."""
    r = s * A
    v = _argmax(F, r, A)[0]
    for b in range(A):
        if F[r + b] == v:
            if k == 0:
                return b
            k -= 1
    return -1
