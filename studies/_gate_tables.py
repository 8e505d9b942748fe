"""The offline half of ``gate_bounds.py``: what gate tables, nearest-neighbour choices and learned
policies can reach on two-decision trees that ``gate_bounds.py --collect`` played exactly.

On the saved trees (``success[k, a0, a1]``; at decisions 0 and 1 the 9 values ``V0``, ``V1``, the modules'
features ``F0``, ``F1`` and the passer's observation ``O0``, ``O1``): no env, no learner of ours. Tables
and kNN are numpy; ``learned_bounds`` fits gradient-boosted trees (scikit-learn). Imported by
``gate_bounds.py`` (``--analyze``); not a study itself (``mas study`` skips ``_`` names).
"""
from __future__ import annotations

import numpy as np

from trainers.algorithms.gate.behaviours import SHOOT


def _state(V, th):
    b = (np.nan_to_num(V, nan=-1.0) >= np.asarray(th)).astype(np.int64)
    return (b << np.arange(V.shape[-1])).sum(-1)


def table_bounds(path, th, folds=2, seed=0, n_values=9):
    """Best gate tables over the binarized values for the collected two-decision trees (the first
    ``n_values`` of the nine: 5 is the gate without the receivers' values, 32 states, Fig. 15).

    one-step: a table pi0(s0) at the first decision, then always dribble-shoot;
    two-step: tables pi0(s0), pi1(s1) for the first two decisions (coordinate ascent), then shoot.
    'fit' = chosen and scored on the same episodes (optimistic); 'held-out' = chosen on the other
    folds, scored on this one (honest estimate of what such a table achieves). 'full state' = the
    per-episode best sequence (the oracle with the episode's own noise)."""
    d = np.load(path)
    S, V0, V1 = d["success"].astype(float), d["V0"], d["V1"]
    N = len(S)
    s0 = _state(V0[..., :n_values], th[:n_values])
    s1 = _state(V1[..., :n_values], th[:n_values])   # [N, 5]
    rng = np.random.default_rng(seed)
    fold = rng.integers(folds, size=N)

    def fit1(idx):
        pi = np.full(512, SHOOT)
        for s in np.unique(s0[idx]):
            m = idx[s0[idx] == s]
            pi[s] = int(np.argmax(S[m, :, SHOOT].sum(0) + 1e-9 * (np.arange(5) == SHOOT)))
        return pi

    def score1(pi, idx):
        return S[idx, pi[s0[idx]], SHOOT].mean()

    def fit2(idx, iters=6):
        pi0, pi1 = fit1(idx), np.full(512, SHOOT)
        for _ in range(iters):
            a0 = pi0[s0[idx]]
            s1i = s1[idx, a0]
            for s in np.unique(s1i):           # pi1 given pi0
                m = idx[s1i == s]
                am = pi0[s0[m]]
                pi1[s] = int(np.argmax(S[m, am, :].sum(0) + 1e-9 * (np.arange(5) == SHOOT)))
            for s in np.unique(s0[idx]):       # pi0 given pi1
                m = idx[s0[idx] == s]
                tot = [S[m, a, pi1[s1[m, a]]].sum() for a in range(5)]
                pi0[s] = int(np.argmax(np.array(tot) + 1e-9 * (np.arange(5) == SHOOT)))
        return pi0, pi1

    def score2(pis, idx):
        pi0, pi1 = pis
        a0 = pi0[s0[idx]]
        return S[idx, a0, pi1[s1[idx, a0]]].mean()

    allidx = np.arange(N)
    out = {"episodes": N, "always shoot": S[:, SHOOT, SHOOT].mean(),
           "full state, 1 decision then shoot": S[:, :, SHOOT].max(1).mean(),
           "full state, 2 decisions then shoot": S.max((1, 2)).mean(),
           "bits table, 1 decision (fit)": score1(fit1(allidx), allidx),
           "bits table, 2 decisions (fit)": score2(fit2(allidx), allidx)}
    h1, h2 = [], []
    for f in range(folds):
        tr, te = allidx[fold != f], allidx[fold == f]
        h1.append(score1(fit1(tr), te) * len(te))
        h2.append(score2(fit2(tr), te) * len(te))
    out["bits table, 1 decision (held-out)"] = sum(h1) / N
    out["bits table, 2 decisions (held-out)"] = sum(h2) / N
    out["distinct s0 states"] = int(len(np.unique(s0)))
    if n_values < 9:
        return out
    # Do the values rank the right behaviour? AUC of each value for "this behaviour, then shoot, scores".
    out["AUC V_shoot -> shoot scores"] = auc(V0[:, 4], S[:, SHOOT, SHOOT])
    out["AUC V_receive_i -> pass i then shoot scores"] = auc(V0[:, 5:9].ravel(), S[:, :4, SHOOT].ravel())
    out["AUC V_pass_i*V_receive_i -> pass i then shoot"] = auc((V0[:, :4] * V0[:, 5:9]).ravel(), S[:, :4, SHOOT].ravel())
    out["P(pass i then shoot scores), mean over i"] = S[:, :4, SHOOT].mean()
    b = (V0[:, 5:9] >= th[5]).ravel()
    out["P(pass i then shoot scores | Vrecv bit=1)"] = S[:, :4, SHOOT].ravel()[b].mean()
    out["P(pass i then shoot scores | Vrecv bit=0)"] = S[:, :4, SHOOT].ravel()[~b].mean()
    out["episodes where shoot scores"] = S[:, SHOOT, SHOOT].mean()
    out["episodes where some pass-then-shoot scores"] = S[:, :4, SHOOT].max(1).mean()
    return out


def knn_bounds(X, S, folds=2, seed=0, ks=(15, 50), chunk=1000):
    """Held-out kNN choice (standardized X) of one behaviour then shoot, and of an open-loop pair then shoot."""
    N = len(S)
    fold = np.random.default_rng(seed).integers(folds, size=N)
    Z = (X - X.mean(0)) / (X.std(0) + 1e-9)
    flat = S.reshape(N, 25)
    out = {}
    for kk in ks:
        h1 = h2 = 0.0
        for f in range(folds):
            tr, te_all = np.flatnonzero(fold != f), np.flatnonzero(fold == f)
            for te in np.array_split(te_all, max(1, len(te_all) // chunk)):   # bounded memory on big trees
                d2 = ((Z[te, None, :] - Z[None, tr, :]) ** 2).sum(-1)
                nn = tr[np.argsort(d2, 1)[:, :kk]]
                h1 += S[te, S[nn, :, SHOOT].mean(1).argmax(1), SHOOT].sum()
                h2 += flat[te, flat[nn].mean(1).argmax(1)].sum()
        out[f"kNN k={kk}: 1 decision / 2 open-loop (held-out)"] = (h1 / N, h2 / N)
    return out


def _fit_predict(X, y, train, test, seed):
    """P(y = 1 | X) on ``test`` from gradient-boosted trees fitted on ``train``; the training mean where
    one class has too few examples to fit (or hold out for early stopping)."""
    from sklearn.ensemble import HistGradientBoostingClassifier
    if len(test) == 0:
        return np.zeros(0)
    if min(np.sum(y[train] == 1), np.sum(y[train] == 0)) < 20:
        return np.full(len(test), y[train].mean() if len(train) else 0.0)
    model = HistGradientBoostingClassifier(max_iter=300, learning_rate=0.05, max_leaf_nodes=15,
                                           min_samples_leaf=40, l2_regularization=1.0, early_stopping=True,
                                           validation_fraction=0.15, random_state=seed)
    return model.fit(X[train], y[train]).predict_proba(X[test])[:, 1]


def _second_choice(X1, S, ended, fit, pred, seed):
    """a1 at decision 1 for the episodes ``pred`` after each a0: argmax over a1 of P(a0, a1, then shoot
    scores | X1[k, a0]), fitted on the episodes ``fit`` (0 where a0 ended the episode)."""
    a1 = np.zeros((len(S), 5), dtype=np.int64)
    for a0 in range(5):
        f, p = fit[~ended[fit, a0]], pred[~ended[pred, a0]]
        q = np.stack([_fit_predict(X1[:, a0], S[:, a0, a], f, p, seed) for a in range(5)], 1)
        if len(p):
            a1[p, a0] = q.argmax(1)
    return a1


def learned_bounds(S, X0, X1, folds=4, seed=0):
    """What a gate learned from these trees over the inputs ``X0`` (decision 0, [N, d]) and ``X1``
    (decision 1 after each a0, [N, 5, d]) scores on held-out episodes, deciding once then shooting, or
    twice then shooting (fitted Q, backwards: the second choice is fitted on one half of the training
    episodes and scored on the other, whose outcomes under it are then the first choice's targets).
    Unlike the oracles it knows nothing of an episode's future: an upper estimate of a value-free gate
    that sees X and has |training folds| episodes' every two-decision outcome to learn from."""
    S = np.asarray(S, dtype=np.int64)
    N = len(S)
    ended = np.isnan(X1).all(-1)             # a0 ended the episode: no decision 1
    X1 = np.nan_to_num(X1, nan=0.0)
    order = np.random.default_rng(seed).permutation(N)
    parts = np.array_split(order, folds)
    one, two = np.zeros(N), np.zeros(N)
    for f in range(folds):
        test = parts[f]
        train = np.concatenate([parts[g] for g in range(folds) if g != f])
        p0 = np.stack([_fit_predict(X0, S[:, a, SHOOT], train, test, seed) for a in range(5)], 1)
        one[test] = S[test, p0.argmax(1), SHOOT]
        halves = np.array_split(train, 2)
        a1_train = np.zeros((N, 5), dtype=np.int64)
        for h in range(2):
            a1_train[halves[1 - h]] = _second_choice(X1, S, ended, halves[h], halves[1 - h], seed)[halves[1 - h]]
        a1_test = _second_choice(X1, S, ended, train, test, seed)
        y0 = S[np.arange(N)[:, None], np.arange(5)[None, :], a1_train]   # [N, a0]: a0, then the learned a1
        p0 = np.stack([_fit_predict(X0, y0[:, a], train, test, seed) for a in range(5)], 1)
        a0 = p0.argmax(1)
        two[test] = S[test, a0, a1_test[test, a0]]
    return {"training episodes per fold": N - len(parts[0]),
            "1 decision then shoot (held-out)": float(one.mean()),
            "2 decisions then shoot (held-out)": float(two.mean()),
            "standard error": float(two.std() / np.sqrt(N))}


def auc(scores, labels):
    s, y = np.asarray(scores, float), np.asarray(labels, int)
    pos, neg = s[y == 1], s[y == 0]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    # P(score_pos > score_neg) + 0.5 P(=)
    gt = (pos[:, None] > neg[None, :]).mean()
    eq = (pos[:, None] == neg[None, :]).mean()
    return float(gt + 0.5 * eq)
