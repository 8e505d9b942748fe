"""The offline half of ``gate_bounds.py``: what gate tables and nearest-neighbour choices over the
9 behaviour values can reach on two-decision trees that ``gate_bounds.py --collect`` played exactly.

Pure numpy on the saved trees (``success[k, a0, a1]``, ``V0[k]``, ``V1[k, a0]``): no env, no learner.
Imported by ``gate_bounds.py`` (``--analyze``); not a benchmark itself (``mas bench`` skips ``_`` names).
"""
from __future__ import annotations

import numpy as np

from trainers.experiments.gate import SHOOT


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


def knn_bounds(X, S, folds=2, seed=0, ks=(15, 50)):
    """Held-out kNN choice (standardized X) of one behaviour then shoot, and of an open-loop pair then shoot."""
    N = len(S)
    fold = np.random.default_rng(seed).integers(folds, size=N)
    Z = (X - X.mean(0)) / (X.std(0) + 1e-9)
    flat = S.reshape(N, 25)
    out = {}
    for kk in ks:
        h1 = h2 = 0.0
        for f in range(folds):
            tr, te = np.flatnonzero(fold != f), np.flatnonzero(fold == f)
            d2 = ((Z[te, None, :] - Z[None, tr, :]) ** 2).sum(-1)
            nn = tr[np.argsort(d2, 1)[:, :kk]]
            h1 += S[te, S[nn, :, SHOOT].mean(1).argmax(1), SHOOT].sum()
            h2 += flat[te, flat[nn].mean(1).argmax(1)].sum()
        out[f"kNN k={kk}: 1 decision / 2 open-loop (held-out)"] = (h1 / N, h2 / N)
    return out


def auc(scores, labels):
    s, y = np.asarray(scores, float), np.asarray(labels, int)
    pos, neg = s[y == 1], s[y == 0]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    # P(score_pos > score_neg) + 0.5 P(=)
    gt = (pos[:, None] > neg[None, :]).mean()
    eq = (pos[:, None] == neg[None, :]).mean()
    return float(gt + 0.5 * eq)
